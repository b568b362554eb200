"""Appendix A.1 as the benchmark scripts edit it, in one place: the script
with its run lengths changed, the frames of its (multi-GB) dump, and a state
of the run rebuilt from one frame (`scripts/bench`, `scripts/discharge-state`
and `scripts/full-run-estimate` import this).
"""
import os, sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
A1 = os.path.join(ROOT, "..", "shared", "inputs", "thesis_a1.in")
SETTLE, TOTAL = 600000, 5600000
COLUMNS = "ITEM: ATOMS x y z vy vz fy fz v_timecopy id"


def source():
    """The script, runnable by Debian's LAMMPS: 29Sep2021 refuses `comm_modify
    mode multi` with its bin neighbor lists (lmpgran accepts either)."""
    return open(A1).read().replace("comm_modify mode multi", "comm_modify mode single")


def with_runs(text, settle, discharge):
    """The script with its two runs cut to `settle` and `discharge` steps
    (numbers or `${var}`); None drops that run."""
    text = text.replace("run 600000", "" if settle is None else f"run {settle}")
    return text.replace("run 5000000", "" if discharge is None else f"run {discharge}")


def frames(dump, steps):
    """The atom rows (split) of the frames at `steps`, read in one pass."""
    want = {str(s): s for s in steps}
    got, rows, at_step, atoms = {}, None, False, False
    with open(dump) as f:
        for line in f:
            line = line.rstrip("\n")
            if line == "ITEM: TIMESTEP":
                if len(got) == len(want):
                    break
                rows, at_step = None, True
            elif at_step:
                at_step, atoms = False, False
                rows = got.setdefault(want[line], []) if line in want else None
            elif rows is None:
                continue
            elif line.startswith("ITEM:"):
                atoms = line.startswith("ITEM: ATOMS")
                if atoms and line != COLUMNS:
                    sys.exit(f"expected the appendix's dump columns, found: {line}")
            elif atoms and line:
                rows.append(line.split())
    missing = sorted(set(steps) - set(got))
    if missing:
        sys.exit(f"steps not found in {dump}: {missing}")
    return got


def write_state(rows, step, out, settling, dump_name):
    """OUTDIR/atoms.in and OUTDIR/in.lmp: the script with the frame's atoms
    placed by `create_atoms single` and `set atom` (no vx, spin or shear
    history: the dump has none), then `run ${nsteps}` with the outlet open,
    or with `settling` still plugged."""
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "atoms.in"), "w") as f:
        for r in rows:
            f.write(f"create_atoms 1 single {r[0]} {r[1]} {r[2]} units box\n")
        # Atom IDs follow creation order.
        for k, r in enumerate(rows):
            f.write(f"set atom {k + 1} vy {r[3]} vz {r[4]}\n")
    head, rest = source().split("create_atoms 1 random 30000 42424 insreg")
    rest = rest.split("# Initial run to settle the particles")[1]
    if settling:
        # The plug stays: the settling's fixes as they are, run for nsteps.
        rest = "\nrun ${nsteps}\n"
    else:
        rest = with_runs(rest, None, "${nsteps}")
    setup = (
        "include atoms.in\n"
        "set type 1 diameter ${dlo} density ${density}\n"
        "dump 1 all custom ${dumpfreq} ${name}.dump x y z vy vz fy fz v_timecopy id\n"
        "thermo_style custom step cpu atoms ke\n"
        "thermo_modify flush yes lost warn\n"
        "run 0\n"
    )
    with open(os.path.join(out, "in.lmp"), "w") as f:
        phase = "Settling" if settling else "Discharge"
        f.write(f"# {phase} restarted from step {step} of {dump_name}\n")
        f.write(head + setup + rest)
