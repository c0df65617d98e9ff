//! Reproducibility: the same bits for 1, 2 or 3 threads (semi-Lagrangian and
//! MacCormack advection); the same seed gives the same frames (another seed, other
//! frames); a run killed between checkpoints and resumed writes frames bit-identical
//! to an uninterrupted run.

use std::path::Path;
use std::sync::atomic::AtomicBool;
use voltrace_sim::{
    frame_path, run, Advection, Event, HeatSourceKind, Lateral, Resume, RunOptions, SimConfig,
    Simulation, State, CHECKPOINT_FILE,
};

/// A grid large enough that its layers are shared among threads.
fn cumulus(dims: [usize; 3]) -> SimConfig {
    let mut cfg = SimConfig::new(dims, 100.0);
    cfg.atmosphere.theta = vec![[0.0, 300.0], [300.0, 299.7], [2400.0, 304.0]];
    cfg.atmosphere.humidity = vec![[0.0, 0.9], [2400.0, 0.5]];
    cfg.atmosphere.perturbation = 0.3;
    cfg.atmosphere.seed = 11;
    cfg.heat_source.kind = HeatSourceKind::Random;
    cfg.heat_source.rate = 0.1;
    cfg.heat_source.scale = Some(300.0);
    cfg.time.dt = 4.0;
    cfg.numerics.vorticity_confinement = 0.02;
    cfg
}

fn bits(s: &State) -> Vec<u64> {
    [&s.u, &s.v, &s.w, &s.theta, &s.q, &s.phi]
        .iter()
        .flat_map(|f| f.data.iter().map(|x| x.to_bits()))
        .collect()
}

#[test]
fn any_thread_count_gives_the_same_bits() {
    let schemes = [Advection::SemiLagrangian, Advection::MacCormack];
    let cases = schemes
        .into_iter()
        .flat_map(|a| [Lateral::Walls, Lateral::Periodic].map(|l| (a, l)));
    for (advection, lateral) in cases {
        let mut cfg = cumulus([40, 36, 24]);
        cfg.grid.lateral = lateral;
        cfg.numerics.advection = advection;
        let mut results = Vec::new();
        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let state = pool.install(|| {
                let mut sim = Simulation::new(&cfg).unwrap();
                for _ in 0..6 {
                    sim.step().unwrap();
                }
                sim.state().clone()
            });
            results.push(bits(&state));
        }
        assert!(
            results[0] == results[1],
            "{advection:?}, {lateral:?}: 1 vs 2 threads differ"
        );
        assert!(
            results[0] == results[2],
            "{advection:?}, {lateral:?}: 1 vs 3 threads differ"
        );
    }
}

fn frames(dir: &Path, n: u64) -> Vec<Vec<u8>> {
    (0..n)
        .map(|f| std::fs::read(frame_path(dir, f)).unwrap())
        .collect()
}

fn small() -> SimConfig {
    let mut cfg = cumulus([10, 10, 16]);
    // Nearly saturated low down, strongly heated: cloud within a minute
    cfg.atmosphere.humidity = vec![[0.0, 0.97], [1600.0, 0.5]];
    cfg.heat_source.rate = 0.5;
    cfg.output.frame_every = 2;
    cfg.output.checkpoint_every = 4;
    cfg
}

#[test]
fn the_seed_decides_the_frames() {
    let never = AtomicBool::new(false);
    let opts = RunOptions {
        steps: 24,
        resume: Resume::Fresh,
    };
    let dirs: Vec<_> = (0..3).map(|_| tempfile::tempdir().unwrap()).collect();
    for (i, dir) in dirs.iter().enumerate() {
        let mut cfg = small();
        cfg.atmosphere.seed = if i == 2 { 12 } else { 11 };
        run(&cfg, dir.path(), &opts, &never, |_| {}).unwrap();
    }
    let f: Vec<_> = dirs.iter().map(|d| frames(d.path(), 13)).collect();
    assert!(f[0] == f[1], "the same seed gave other frames");
    assert!(f[0][12] != f[2][12], "another seed gave the same frame");
}

#[test]
fn a_resumed_run_writes_the_same_frames() {
    let never = AtomicBool::new(false);
    let cfg = small();
    let to = |steps| RunOptions {
        steps,
        resume: Resume::Auto,
    };

    // Straight through: 24 steps, frames 0..=12
    let straight = tempfile::tempdir().unwrap();
    let s = run(&cfg, straight.path(), &to(24), &never, |_| {}).unwrap();
    assert_eq!(s.frames, (0..=12).collect::<Vec<_>>());
    assert!(!s.resumed);
    let reference = frames(straight.path(), 13);
    // ... with cloud in them by the end, so the comparisons mean something
    let last = voltrace_core::grid::npy::read(&frame_path(straight.path(), 12)).unwrap();
    assert!(last.data.iter().any(|&v| v > 0.0), "no cloud formed");

    // Killed at step 18, after the checkpoint at step 16: keep that checkpoint
    let killed = tempfile::tempdir().unwrap();
    let dir = killed.path();
    let saved = dir.join("at_16.bin");
    run(&cfg, dir, &to(18), &never, |e| {
        if let Event::Checkpoint { step: 16 } = e {
            std::fs::copy(dir.join(CHECKPOINT_FILE), &saved).unwrap();
        }
    })
    .unwrap();
    std::fs::rename(&saved, dir.join(CHECKPOINT_FILE)).unwrap();
    // ... and rerun to the end: it resumes at step 16
    let s = run(&cfg, dir, &to(24), &never, |_| {}).unwrap();
    assert!(s.resumed);
    assert_eq!((s.start_step, s.end_step), (16, 24));
    assert_eq!(s.frames, vec![9, 10, 11, 12]);
    assert!(frames(dir, 13) == reference, "resumed frames differ");

    // Halfway, then on: the same again, and the checkpoints agree
    let halves = tempfile::tempdir().unwrap();
    run(&cfg, halves.path(), &to(12), &never, |_| {}).unwrap();
    let s = run(&cfg, halves.path(), &to(24), &never, |_| {}).unwrap();
    assert_eq!(s.start_step, 12);
    assert!(frames(halves.path(), 13) == reference);
    assert_eq!(
        std::fs::read(halves.path().join(CHECKPOINT_FILE)).unwrap(),
        std::fs::read(straight.path().join(CHECKPOINT_FILE)).unwrap()
    );

    // An interrupt stops after the step in progress and checkpoints it
    let stopped = tempfile::tempdir().unwrap();
    let stop = AtomicBool::new(false);
    let s = run(&cfg, stopped.path(), &to(24), &stop, |e| {
        if let Event::Step(st) = e {
            if st.step == 5 {
                stop.store(true, std::sync::atomic::Ordering::SeqCst);
            }
        }
    })
    .unwrap();
    assert!(s.interrupted);
    assert_eq!(s.end_step, 5);
    let s = run(&cfg, stopped.path(), &to(24), &never, |_| {}).unwrap();
    assert_eq!(s.start_step, 5);
    assert!(frames(stopped.path(), 13) == reference);

    // Another set-up may not resume from this checkpoint
    let mut other = cfg.clone();
    other.time.dt = 3.0;
    let e = run(&other, stopped.path(), &to(30), &never, |_| {}).unwrap_err();
    assert!(e.to_string().contains("different set-up"), "{e}");
    // ... unless asked to start over
    let s = run(
        &other,
        stopped.path(),
        &RunOptions {
            steps: 2,
            resume: Resume::Fresh,
        },
        &never,
        |_| {},
    )
    .unwrap();
    assert_eq!((s.start_step, s.end_step), (0, 2));

    // A damaged checkpoint is refused, naming the file
    let ck = stopped.path().join(CHECKPOINT_FILE);
    let mut bytes = std::fs::read(&ck).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 1;
    std::fs::write(&ck, bytes).unwrap();
    let e = run(&other, stopped.path(), &to(4), &never, |_| {}).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("checkpoint.bin") && msg.contains("corrupt"),
        "{msg}"
    );
}
