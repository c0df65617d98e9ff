//! Running a set-up to files: cloud-water frames every `output.frame_every` steps and a
//! checkpoint every `output.checkpoint_every` steps (and at the end, and when
//! interrupted), resuming from the checkpoint in the output folder when there is one.
//!
//! Files in the output folder:
//! - `ql_NNNN.npy`: frame `N` (four digits at least), the cloud water `q_l` (kg/kg,
//!   float32, numpy shape `(nz, ny, nx)`, z up) at step `N * frame_every`; frame 0 is
//!   the initial state.
//! - `ql_NNNN.vdb` with `output.vdb = true`: the same grid (`density`, a fog volume) in
//!   OpenVDB, world units metres, voxel `(i, j, k)` centred at `(i + 1/2, j + 1/2, k + 1/2) h`.
//! - `ql_fine_NNNN.npy` (and `.vdb`) with `output.upsample = 2` or `4`: the frame
//!   upsampled that many times finer per axis with wavelet-turbulence detail
//!   ([`upsample()`](crate::upsample())), cells of `h / upsample`.
//! - `checkpoint.bin`: the full state ([`checkpoint`](crate::checkpoint)).
//!
//! Every file is written to a temporary name and renamed into place, so a killed run
//! never leaves a partial one; frames rewritten after a resume are bit-identical to
//! those an uninterrupted run writes.

use crate::checkpoint;
use crate::config::{Lateral, SimConfig};
use crate::error::SimError;
use crate::field::Field;
use crate::sim::{Simulation, StepStats};
use crate::upsample::{upsample, UpsampleParams};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// The checkpoint's file name inside the output folder.
pub const CHECKPOINT_FILE: &str = "checkpoint.bin";

/// Frame `frame`'s `.npy` file in `out`: `out/ql_NNNN.npy`.
pub fn frame_path(out: &Path, frame: u64) -> PathBuf {
    out.join(format!("ql_{frame:04}.npy"))
}

/// Frame `frame`'s upsampled `.npy` file in `out`: `out/ql_fine_NNNN.npy`.
pub fn fine_frame_path(out: &Path, frame: u64) -> PathBuf {
    out.join(format!("ql_fine_{frame:04}.npy"))
}

/// What to do with a checkpoint found in the output folder.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Resume {
    /// Continue from it if there is one (an error if it is from another set-up),
    /// else start afresh.
    #[default]
    Auto,
    /// Continue from it; an error if there is none.
    Require,
    /// Ignore it and start afresh (it is overwritten at the first checkpoint).
    Fresh,
}

/// Options of [`run`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RunOptions {
    /// Run until this many steps have been taken in all (a resumed run counts the
    /// steps before it).
    pub steps: u64,
    /// Checkpoint handling.
    pub resume: Resume,
}

/// Progress reports from [`run`].
#[derive(Clone, Debug)]
pub enum Event<'a> {
    /// About to step from `from` to `to` (`resumed`: from a checkpoint).
    Start {
        /// Steps already taken.
        from: u64,
        /// Steps at the end.
        to: u64,
        /// Whether the state came from a checkpoint.
        resumed: bool,
    },
    /// A step finished.
    Step(&'a StepStats),
    /// A frame was written.
    Frame {
        /// Frame number.
        frame: u64,
        /// Its `.npy` file.
        path: &'a Path,
    },
    /// A checkpoint was written after `step` steps.
    Checkpoint {
        /// Steps taken.
        step: u64,
    },
}

/// What [`run`] did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunSummary {
    /// Steps taken before this run (from the checkpoint).
    pub start_step: u64,
    /// Steps taken at the end.
    pub end_step: u64,
    /// Whether it resumed from a checkpoint.
    pub resumed: bool,
    /// Whether it stopped early on `cancel`.
    pub interrupted: bool,
    /// Frames written, in order.
    pub frames: Vec<u64>,
    /// Checkpoints written.
    pub checkpoints: usize,
    /// Pressure iterations of all steps taken.
    pub iterations: usize,
    /// Most pressure iterations in one step.
    pub max_iterations: usize,
    /// Largest relative residual of a pressure solve.
    pub max_residual: f64,
    /// The last step's statistics.
    pub last: Option<StepStats>,
    /// Wall-clock seconds of all steps taken: advection, pressure projection, whole
    /// steps (frames and checkpoints not included).
    pub seconds: [f64; 3],
}

/// Writes the frame of `sim`'s current state (`.npy`, and `.vdb` if asked; the
/// upsampled frame too with `output.upsample`).
pub fn write_frame(sim: &Simulation, out: &Path, frame: u64) -> Result<PathBuf, SimError> {
    let q_l = sim.cloud_water();
    let path = frame_path(out, frame);
    write_grid(&path, &q_l, sim.domain().h, sim.config().output.vdb)?;
    let cfg = sim.config();
    if cfg.output.upsample > 1 {
        let s = sim.state();
        let params = UpsampleParams {
            factor: cfg.output.upsample,
            time: cfg.upsample_time(),
            seed: cfg.atmosphere.seed,
        };
        let fine = upsample(sim.domain(), &s.u, &s.v, &s.w, &q_l, &params)?;
        let h_fine = sim.domain().h / params.factor as f64;
        write_grid(
            &fine_frame_path(out, frame),
            &fine.field,
            h_fine,
            cfg.output.vdb,
        )?;
    }
    Ok(path)
}

/// Writes a cell-centred field of cell edge `h` to `path` (`.npy`), and beside it as
/// `.vdb` with `vdb`.
fn write_grid(path: &Path, q_l: &Field, h: f64, vdb: bool) -> Result<(), SimError> {
    let data: Vec<f32> = q_l.data.iter().map(|&v| v as f32).collect();
    voltrace_core::grid::npy::write(path, q_l.dims, &data)?;
    if vdb {
        let transform = voltrace_vdb::Transform::scale_translate(
            glam::DVec3::splat(h),
            glam::DVec3::splat(0.5 * h),
        );
        let mut g = voltrace_vdb::VdbGrid::from_dense(
            "density",
            [0, 0, 0],
            q_l.dims,
            &data,
            0.0,
            transform,
        )?;
        g.metadata.set(
            "class",
            voltrace_vdb::MetaValue::String("fog volume".into()),
        );
        let vdb = path.with_extension("vdb");
        voltrace_vdb::write(&vdb, &[g], &voltrace_vdb::WriteOptions::default())?;
    }
    Ok(())
}

/// Runs `cfg` into the folder `out` (created if missing) to `opts.steps` steps,
/// stopping after the step in progress once `cancel` is set (the state is then
/// checkpointed, so nothing is lost). `on_event` hears of every step, frame and
/// checkpoint.
pub fn run(
    cfg: &SimConfig,
    out: &Path,
    opts: &RunOptions,
    cancel: &AtomicBool,
    mut on_event: impl FnMut(Event<'_>),
) -> Result<RunSummary, SimError> {
    std::fs::create_dir_all(out).map_err(|source| SimError::Io {
        path: out.to_owned(),
        source,
    })?;
    let ckpt = out.join(CHECKPOINT_FILE);
    let periodic = cfg.grid.lateral == Lateral::Periodic;
    let fingerprint = cfg.fingerprint();
    let k_frame = cfg.output.frame_every;
    let k_ckpt = cfg.output.checkpoint_every;
    let mut summary = RunSummary::default();

    // The state: from the checkpoint, or the initial one
    let have_ckpt = ckpt.exists();
    let mut sim = match (opts.resume, have_ckpt) {
        (Resume::Require, false) => {
            return Err(SimError::Checkpoint {
                path: ckpt,
                message: "no checkpoint to resume from".into(),
            })
        }
        (Resume::Auto | Resume::Require, true) => {
            let c = checkpoint::load(&ckpt)?;
            if c.fingerprint != fingerprint || c.periodic != periodic {
                return Err(SimError::Checkpoint {
                    path: ckpt,
                    message: "written by a different set-up (grid, time step, atmosphere, \
                              heat source, physics or numerics changed); start over with \
                              --fresh or use another output folder"
                        .into(),
                });
            }
            summary.resumed = true;
            Simulation::from_state(cfg, c.state).map_err(|e| SimError::Checkpoint {
                path: ckpt.clone(),
                message: e.to_string(),
            })?
        }
        _ => Simulation::new(cfg)?,
    };
    summary.start_step = sim.state().step;
    on_event(Event::Start {
        from: summary.start_step,
        to: opts.steps.max(summary.start_step),
        resumed: summary.resumed,
    });
    if !summary.resumed {
        let path = write_frame(&sim, out, 0)?;
        summary.frames.push(0);
        on_event(Event::Frame {
            frame: 0,
            path: &path,
        });
    }

    // Step, writing frames and checkpoints
    let mut saved_at = summary.resumed.then_some(summary.start_step);
    while sim.state().step < opts.steps {
        if cancel.load(Ordering::SeqCst) {
            summary.interrupted = true;
            break;
        }
        let stats = sim.step()?;
        summary.iterations += stats.projection.iterations;
        summary.max_iterations = summary.max_iterations.max(stats.projection.iterations);
        summary.max_residual = summary.max_residual.max(stats.projection.residual);
        for (t, s) in summary.seconds.iter_mut().zip(stats.seconds) {
            *t += s;
        }
        on_event(Event::Step(&stats));
        let step = stats.step;
        summary.last = Some(stats);
        if step % k_frame == 0 {
            let frame = step / k_frame;
            let path = write_frame(&sim, out, frame)?;
            summary.frames.push(frame);
            on_event(Event::Frame { frame, path: &path });
        }
        if step % k_ckpt == 0 || step == opts.steps {
            checkpoint::save(&ckpt, fingerprint, sim.state(), periodic)?;
            saved_at = Some(step);
            summary.checkpoints += 1;
            on_event(Event::Checkpoint { step });
        }
    }
    // Nothing lost on an interrupt (or a fresh run asked for no steps)
    let step = sim.state().step;
    if saved_at != Some(step) {
        checkpoint::save(&ckpt, fingerprint, sim.state(), periodic)?;
        summary.checkpoints += 1;
        on_event(Event::Checkpoint { step });
    }
    summary.end_step = step;
    Ok(summary)
}
