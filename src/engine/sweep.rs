//! One force evaluation: the pair pass, then one sweep over the atoms,
//! chunk by chunk, doing the post-force fixes in definition order and the
//! integrator's half-steps (see [`System::compute_forces`]).

use super::error::RunError;
use super::system::Step;
use crate::fix::PostForce;
use crate::pair::gran_hertz_history;
use std::time::Instant;

/// What the sweep after the pair pass keeps from step to step, so that it
/// allocates nothing (see [`super::reuse`]).
#[derive(Clone, Debug, Default)]
pub struct SweepMemory {
    posts: super::reuse::Reused,
    views_by_wall: super::reuse::Reused,
    views: super::reuse::Reused,
    jobs: super::reuse::Reused,
    results: super::reuse::Reused,
    pass: super::schedule::PassMemory,
}

impl Step<'_> {
    /// Pair forces, then, chunk by chunk of atoms, the post-force fixes in
    /// definition order and (when `integrate`) the second half-step, and
    /// (when `next_initial`) the next step's first half-step: one sweep
    /// over the atoms after the pair pass, with the same operations per
    /// atom, in the same order, as separate passes would do.
    pub(super) fn compute_forces(
        &mut self,
        update: bool,
        integrate: bool,
        next_initial: bool,
    ) -> Result<(), RunError> {
        let chunk = self.state.neigh.chunk;
        use crate::fix::nve_sphere::{final_chunk, final_then_initial_chunk, initial_chunk, Moved};
        use crate::fix::wall_gran_region::{AtomsChunk, WallChunk, WallParams};
        let t0 = Instant::now();
        let d = self.scene.domain.as_ref().expect("box");
        let prd = [d.prd(0), d.prd(1), d.prd(2)];
        let dt = self.scene.dt;
        let h = self.half_step();
        let a = &mut self.state.atoms;
        let paired = match &self.scene.pair {
            Some(p) => {
                let (mut f, mut t) = (std::mem::take(&mut a.f), std::mem::take(&mut a.torque));
                // Only a step that nothing observes before the next one
                // (fused with it) can skip the virial that pressure needs.
                let virial = !(integrate && next_initial);
                let pass = gran_hertz_history::compute(
                    p,
                    &mut self.state.neigh.pairlist,
                    a,
                    prd,
                    (dt, virial),
                    update,
                    self.state.run.uniform_atoms,
                    (&mut f, &mut t, self.state.forces_zeroed),
                    &mut self.work.pair_memory,
                );
                (a.f, a.torque) = (f, t);
                self.state.virial = pass.virial;
                if let (Some(d), true) = (pass.deep, update) {
                    let what = format!(
                        "Atoms {} and {} overlap by {:.3} radii while approaching at {:.4e} at step {}",
                        a.id[d.i], a.id[d.j], d.overlap, d.speed, self.state.step
                    );
                    if d.passing {
                        return Err(RunError::PassingThrough {
                            i: a.id[d.i],
                            j: a.id[d.j],
                            overlap: d.overlap,
                            speed: d.speed,
                            step: self.state.step,
                        });
                    }
                    // Squeezed slowly, as a dense random start relaxes
                    // (LAMMPS carries on, and so does this): warn once.
                    if !self.state.run.deep_warned {
                        self.state.run.deep_warned = true;
                        self.work.warnings.push(format!(
                            "{what}: too slow to pass through, but deeper than the Hertz model describes"
                        ));
                    }
                }
                true
            }
            None => false,
        };
        self.state.forces_zeroed = false;
        self.work.stats.add("pair", t0);
        let t1 = Instant::now();
        self.work.stats.pair_time += (t1 - t0).as_secs_f64();

        /// A fix's work in the sweep; a wall's history views go apart.
        enum Post<'a> {
            Field(&'a dyn crate::fix::FieldForce),
            Wall(WallParams<'a>),
        }
        struct Job<'a, 'w> {
            c: usize,
            x: &'a mut [[f64; 3]],
            v: &'a mut [[f64; 3]],
            w: &'a mut [[f64; 3]],
            f: &'a mut [[f64; 3]],
            t: &'a mut [[f64; 3]],
            walls: &'w mut [WallChunk<'a>],
        }
        let nve = self
            .scene
            .fixes
            .iter()
            .filter(|f| f.integrates_spheres())
            .count();
        let (radius, rmass) = (&a.radius, &a.rmass);
        let uniform_mass = self.state.run.uniform_atoms.map(|(_, m0)| m0);
        // The job lists live on memory kept from the last step (a step
        // allocates nothing): the post-force fixes in order, each wall's
        // history views (by wall, then regrouped by chunk), the jobs.
        let memory = &mut self.work.sweep_memory;
        let nchunks = a.x.len().div_ceil(chunk.max(1));
        let mut post: Vec<Post> = memory.posts.take();
        let mut by_wall: Vec<Option<WallChunk>> = memory.views_by_wall.take();
        for (fix, state) in self.scene.fixes.iter().zip(&mut self.state.fixes) {
            match fix.post_force(state) {
                Some(PostForce::Field(field)) => post.push(Post::Field(field)),
                Some(PostForce::Wall(params, history)) => {
                    by_wall.extend(history.chunks_mut().take(nchunks).map(Some));
                    post.push(Post::Wall(params));
                }
                None => {}
            }
        }
        let nwalls = post.iter().filter(|p| matches!(p, Post::Wall(_))).count();
        assert_eq!(
            by_wall.len(),
            nwalls * nchunks,
            "one history view per wall and chunk"
        );
        let mut views: Vec<WallChunk> = memory.views.take();
        for c in 0..nchunks {
            for w in 0..nwalls {
                views.extend(by_wall[w * nchunks + c].take());
            }
        }
        memory.views_by_wall.put(by_wall);
        let mut chunk_views = views.chunks_mut(nwalls.max(1));
        let mut jobs: Vec<Job> = memory.jobs.take();
        jobs.extend(
            a.x.chunks_mut(chunk)
                .zip(a.v.chunks_mut(chunk))
                .zip(a.omega.chunks_mut(chunk))
                .zip(a.f.chunks_mut(chunk))
                .zip(a.torque.chunks_mut(chunk))
                .enumerate()
                .map(|(c, ((((x, v), w), f), t))| Job {
                    c,
                    x,
                    v,
                    w,
                    f,
                    t,
                    walls: if nwalls > 0 {
                        chunk_views.next().expect("views for every chunk")
                    } else {
                        &mut []
                    },
                }),
        );
        /// What the sweep found in one chunk.
        struct Swept {
            /// Wall contacts within the region's limit.
            walls_ok: bool,
            /// A non-finite force or velocity.
            bad: bool,
            /// The next first half-step's top speed (summed over nve fixes).
            speed: f64,
            /// That half-step's position check.
            nonfinite: bool,
            /// The chunk's forces were cleared for the next pair pass.
            cleared: bool,
        }
        let mut results: Vec<Swept> = memory.results.take();
        // Mostly on the core that has just summed the chunk's forces (the
        // same run of chunks as the pair pass's).
        super::schedule::from_both_ends(&mut jobs, &mut results, &mut memory.pass, |job| {
            let Job {
                c,
                x,
                v,
                w,
                f,
                t,
                walls,
            } = job;
            let r = c * chunk..c * chunk + x.len();
            let (rad, m) = (&radius[r.clone()], &rmass[r]);
            if !paired {
                f.as_flattened_mut().fill(0.0);
                t.as_flattened_mut().fill(0.0);
            }
            let mut ok = true;
            let mut walls = walls.iter_mut();
            // A constant force on equal masses (gravity) right before a
            // wall that passes over every atom anyway is added in that
            // pass (one pass over the forces fewer; the same sums in the
            // same order).
            let mut first = None;
            for (k, p) in post.iter().enumerate() {
                let ac = AtomsChunk {
                    x,
                    v,
                    omega: w,
                    radius: rad,
                    rmass: m,
                };
                match p {
                    Post::Field(field) => {
                        let folded = match (uniform_mass, post.get(k + 1)) {
                            (Some(m0), Some(Post::Wall(wp))) if wp.adds_first() => {
                                field.constant_force(m0)
                            }
                            _ => None,
                        };
                        match folded {
                            Some(c) => first = Some(c),
                            None => field.add(&ac, f, t, uniform_mass),
                        }
                    }
                    Post::Wall(wp) => {
                        let hc = walls.next().expect("one history view per wall").reborrow();
                        ok &= wp.post_force_chunk(ac, hc, f, t, first.take(), dt, update);
                    }
                }
            }
            let (mut bad, mut speed, mut nonfinite) = (false, 0.0, false);
            let mut cleared = false;
            if integrate && next_initial && nve == 1 {
                // A few hundred atoms at a time, so that each piece's
                // forces are cleared while still in the L1 cache:
                // nothing reads them again (an error report would, so
                // a bad piece keeps them).
                const PIECE: usize = 256;
                let mut vmax2 = 0.0f64;
                cleared = paired;
                let pieces = x
                    .chunks_mut(PIECE)
                    .zip(v.chunks_mut(PIECE))
                    .zip(w.chunks_mut(PIECE))
                    .zip(f.chunks_mut(PIECE).zip(t.chunks_mut(PIECE)))
                    .zip(rad.chunks(PIECE).zip(m.chunks(PIECE)));
                for ((((xp, vp), wp), (fp, tp)), (rp, mp)) in pieces {
                    let (b, mc) = final_then_initial_chunk(&h, (xp, vp, wp), (fp, tp, rp, mp));
                    bad |= b;
                    vmax2 = vmax2.max(mc.vmax2);
                    nonfinite |= mc.nonfinite;
                    if paired && !b && !mc.nonfinite {
                        fp.as_flattened_mut().fill(0.0);
                        tp.as_flattened_mut().fill(0.0);
                    } else {
                        cleared = false;
                    }
                }
                speed = vmax2.sqrt();
            } else if integrate {
                for _ in 0..nve {
                    bad |= final_chunk(&h, (v, w), (f, t, rad, m));
                }
                if next_initial && !bad {
                    for _ in 0..nve {
                        let mc = initial_chunk(&h, (x, v, w), (f, t, rad, m));
                        speed += mc.vmax2.sqrt();
                        nonfinite |= mc.nonfinite;
                    }
                }
            }
            Swept {
                walls_ok: ok,
                bad,
                speed,
                nonfinite,
                cleared,
            }
        });
        memory.jobs.put(jobs);
        memory.views.put(views);
        memory.posts.put(post);
        let walls_ok = results.iter().all(|r| r.walls_ok);
        let bad = results.iter().any(|r| r.bad);
        let cleared = results.iter().all(|r| r.cleared);
        let speed = results.iter().map(|r| r.speed).fold(0.0, f64::max);
        let nonfinite = results.iter().any(|r| r.nonfinite);
        memory.results.put(results);
        if !walls_ok {
            return Err(RunError::TooManyWallContacts);
        }
        self.state.forces_zeroed = cleared;
        if integrate && next_initial && !bad {
            self.state.pending_initial = Some(Moved {
                vmax2: speed * speed,
                nonfinite,
            });
        }
        self.work.stats.add("fixes and integration", t1);
        self.work.stats.modify_time += t1.elapsed().as_secs_f64();
        if bad || (integrate && nve == 0) {
            self.view().check_finite()?;
        }
        Ok(())
    }
}
