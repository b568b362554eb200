#!/usr/bin/env python3
"""Read lmpgran's logs with the log readers LAMMPS users have and check
that they get what they get from Debian LAMMPS's log of the same script.

    log_readers.py NAME LMPGRAN_LOG LAMMPS_LOG [NAME LMPGRAN_LOG LAMMPS_LOG ...]

Readers: `lammps-logfile` (PyPI) and pizza.py's log tool (PyPI
`pizza-py`, Sandia's Pizza.py 2013 packaging, written for Python 2: it is
ported here on the fly, mechanically, into a temporary directory: tabs
expanded, print/raise/has_key/xrange/map/sort(cmp) rewritten; its parsing is
untouched). Run with the venv scripts/log-readers-venv makes.

For each pair: every reader gives the same runs, columns and rows (Step
exact, other values to 1e-6 relative, CPU and other clock columns
skipped), or fails alike on both logs; and lmpgran's thermo blocks have
LAMMPS's layout: the header right after "Per MPI rank memory allocation",
and inside the table no line LAMMPS's table does not have.
Prints one line per check; exit 1 on any difference.
"""

import importlib.util
import math
import os
import re
import sys
import tempfile

CLOCK = {"CPU", "T/CPU", "S/CPU", "CPULeft", "Elapsed", "Elaplong", "TimeRemain"}
NUMBER = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^[-+]?(nan|inf)$", re.I)


def pizza_log_module():
    """pizza.py's log.py from the installed pizza-py, ported to Python 3."""
    spec = importlib.util.find_spec("pizza")
    if spec is None or not spec.submodule_search_locations:
        raise SystemExit("pizza-py is not installed (scripts/log-readers-venv installs it)")
    src = os.path.join(list(spec.submodule_search_locations)[0], "log.py")
    text = open(src).read().expandtabs(8)
    text = re.sub(r"raise StandardError\s*,\s*(.+)", r"raise Exception(\1)", text)
    text = re.sub(r"self\.ptr\.has_key\((\w+)\)", r"(\1 in self.ptr)", text)
    text = text.replace("xrange(", "range(")
    text = text.replace("map = range(self.nvec)", "map = list(range(self.nvec))")
    text = text.replace("self.data.append(map(float,words))", "self.data.append([float(w) for w in words])")
    text = text.replace("print >>f,self.data[i][map[j]],", "print(self.data[i][map[j]], end=' ', file=f)")
    text = text.replace("print >>f", "print(file=f)")
    text = re.sub(r'print "read %d log entries" % self.nlen', 'print("read %d log entries" % self.nlen)', text)
    text = re.sub(r"print int\((.+)\),", r"print(int(\1), end=' ')", text)
    text = re.sub(r"^(\s*)print\s*$", r"\1print()", text, flags=re.M)
    text = text.replace("open(file,'rb')", "open(file,'r')")
    text = text.replace("self.data.sort(self.compare)",
                        "self.data.sort(key=__import__('functools').cmp_to_key(self.compare))")
    d = tempfile.mkdtemp(prefix="pizza-log-")
    path = os.path.join(d, "pizza_log.py")
    with open(path, "w") as f:
        f.write(text)
    spec = importlib.util.spec_from_file_location("pizza_log", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def read_lammps_logfile(path):
    import lammps_logfile

    f = lammps_logfile.File(path)
    runs = []
    for part in f.partial_logs:
        cols = list(part.keys())
        rows = list(zip(*[list(map(float, part[c])) for c in cols])) if cols else []
        runs.append((cols, rows))
    return runs


def read_pizza(mod, path):
    import contextlib
    import io

    with contextlib.redirect_stdout(io.StringIO()):
        lg = mod.log(path)
    cols = list(lg.names)
    vecs = [list(map(float, lg.get(c))) for c in cols]
    return [(cols, list(zip(*vecs)))]


def outcome(reader, path):
    try:
        return ("ok", reader(path))
    except Exception as e:  # a reader failing is a result to compare
        return ("fails", type(e).__name__)


def close(a, b):
    if math.isnan(a) and math.isnan(b):
        return True
    return a == b or abs(a - b) <= 1e-6 * max(abs(a), abs(b))


def compare(name, reader_name, got, want):
    """Messages for each difference between lmpgran's reading and LAMMPS's."""
    if got[0] != want[0]:
        return [f"{name}: {reader_name} {got[0]} on lmpgran's log ({got[1] if got[0] == 'fails' else 'read'}), "
                f"{want[0]} on LAMMPS's ({want[1] if want[0] == 'fails' else 'read'})"]
    if got[0] == "fails":
        if got[1] != want[1]:
            return [f"{name}: {reader_name} fails with {got[1]} on lmpgran's log, {want[1]} on LAMMPS's"]
        return []
    g, w = got[1], want[1]
    out = []
    if len(g) != len(w):
        out.append(f"{name}: {reader_name} reads {len(g)} runs from lmpgran's log, {len(w)} from LAMMPS's")
    for k, ((gc, gr), (wc, wr)) in enumerate(zip(g, w)):
        if gc != wc:
            out.append(f"{name}: {reader_name} run {k}: columns {gc} from lmpgran's log, {wc} from LAMMPS's")
            continue
        if len(gr) != len(wr):
            out.append(f"{name}: {reader_name} run {k}: {len(gr)} rows from lmpgran's log, {len(wr)} from LAMMPS's")
        for i, (a, b) in enumerate(zip(gr, wr)):
            for c, x, y in zip(gc, a, b):
                exact = c == "Step"
                if c in CLOCK:
                    continue
                if (x != y) if exact else not close(x, y):
                    out.append(f"{name}: {reader_name} run {k} row {i} {c}: {x!r} from lmpgran's log, {y!r} from LAMMPS's")
                    break
    return out


def tables(lines):
    """Each thermo block: (index of the memory line, header, body lines)."""
    out = []
    stop = ("Loop time", "ERROR", "Fix halt condition", "Total wall time")
    i = 0
    while i < len(lines):
        if lines[i].startswith("Per MPI rank memory allocation"):
            header = lines[i + 1] if i + 1 < len(lines) else ""
            body = []
            j = i + 2
            while j < len(lines) and not any(s in lines[j] for s in stop) \
                    and not lines[j].startswith("Per MPI rank memory allocation"):
                body.append(lines[j])
                j += 1
            out.append((i, header, body))
            i = j
        else:
            i += 1
    return out


def words_only(line):
    """A table line that is not a row of numbers, without LAMMPS's source location."""
    if all(NUMBER.match(t) for t in line.split()):
        return None
    return re.sub(r"\s*\(src/[^)]*\)\s*$", "", line.rstrip())


def layout(name, ours, theirs):
    a = tables(open(ours, errors="replace").read().splitlines())
    b = tables(open(theirs, errors="replace").read().splitlines())
    out = []
    if len(a) != len(b):
        out.append(f"{name}: {len(a)} thermo blocks in lmpgran's log, {len(b)} in LAMMPS's")
    for k, ((_, ha, ba), (_, hb, bb)) in enumerate(zip(a, b)):
        if ha.split() != hb.split():
            out.append(f"{name}: block {k}: after the memory line lmpgran has {ha!r}, LAMMPS {hb!r}")
        wa = [w for w in map(words_only, ba) if w]
        wb = [w for w in map(words_only, bb) if w]
        extra = [w for w in wa if w not in wb]
        if extra:
            out.append(f"{name}: block {k}: lines inside lmpgran's table that LAMMPS's has not: {extra}")
    return out


def main(argv):
    if len(argv) < 3 or len(argv) % 3:
        print(__doc__)
        return 2
    pizza = pizza_log_module()
    readers = [("lammps-logfile", read_lammps_logfile), ("pizza.py log", lambda p: read_pizza(pizza, p))]
    problems = []
    for k in range(0, len(argv), 3):
        name, ours, theirs = argv[k:k + 3]
        p = layout(name, ours, theirs)
        print(f"{name}: layout {'differs' if p else 'as LAMMPS'}")
        problems += p
        for rname, reader in readers:
            got, want = outcome(reader, ours), outcome(reader, theirs)
            p = compare(name, rname, got, want)
            if want[0] == "ok":
                what = "; ".join(f"run {i}: {len(r)} rows of {' '.join(c)}" for i, (c, r) in enumerate(want[1]))
            else:
                what = f"fails ({want[1]})"
            print(f"{name}: {rname}: {'DIFFERS' if p else 'same'} (LAMMPS's log: {what})")
            problems += p
    for m in problems:
        print("MISMATCH " + m)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
