//! `voltrace simulate`: run the cumulus-convection model (Kajiya & Von Herzen 1984,
//! section 5.1; docs/CUMULUS.md) from a set-up file, writing the cloud water as
//! density frames `OUT/ql_NNNN.npy` and checkpoints `OUT/checkpoint.bin`. A rerun
//! of the same command resumes from the checkpoint.

use anyhow::Result;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;
use voltrace_sim::{Event, Resume, RunOptions, SimConfig};

/// Simulate a cumulus cloud (see docs/CUMULUS.md) and write its frames.
#[derive(clap::Args, Debug)]
pub struct SimulateArgs {
    /// Set-up file (TOML), e.g. scenes/cumulus/paper.toml.
    pub file: PathBuf,
    /// Output folder (created if missing): ql_NNNN.npy, the cloud water q_l (kg/kg,
    /// numpy index [z][y][x]) every output.frame_every steps, frame N at step
    /// N * frame_every; checkpoint.bin, the full state. When it holds a checkpoint of
    /// the same set-up the run resumes from it.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Steps to run to, in all (default time.steps of the file).
    #[arg(long)]
    pub steps: Option<u64>,
    /// Require a checkpoint to resume from (an error without one).
    #[arg(long, conflicts_with = "fresh")]
    pub resume: bool,
    /// Start from the initial state even if the folder holds a checkpoint.
    #[arg(long)]
    pub fresh: bool,
    /// Also write each frame as OpenVDB (ql_NNNN.vdb), as output.vdb = true.
    #[arg(long)]
    pub vdb: bool,
    /// Print a line per frame: time, largest wind, cloud cells, base, top, largest q_l,
    /// pressure iterations.
    #[arg(long)]
    pub log: bool,
    /// No progress bar or summary.
    #[arg(short, long)]
    pub quiet: bool,
}

/// Set by the first SIGINT / SIGTERM: the run stops after the step in progress and
/// writes a checkpoint.
static CANCEL: AtomicBool = AtomicBool::new(false);

pub fn run(a: SimulateArgs) -> Result<()> {
    crate::output::check_folder("-o", &a.output, &[&a.file])?;
    let mut cfg = SimConfig::load(&a.file)?;
    if a.vdb {
        cfg.output.vdb = true;
    }
    let steps = a.steps.unwrap_or(cfg.time.steps);
    let resume = match (a.resume, a.fresh) {
        (true, _) => Resume::Require,
        (_, true) => Resume::Fresh,
        _ => Resume::Auto,
    };
    let _ = ctrlc::set_handler(|| {
        if CANCEL.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        eprintln!(
            "\ninterrupt: finishing the step in progress and writing a checkpoint \
             (interrupt again to quit at once)"
        );
    });

    let bar = if a.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(steps)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} simulating [{bar:30}] step {pos}/{len} {elapsed} (eta {eta}) {msg}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    let start = Instant::now();
    let mut first = 0;
    let mut last: Option<voltrace_sim::StepStats> = None;
    if a.log {
        eprintln!(" frame    t (s) |uv|max   w max   cloud  base m   top m q_l g/kg   CG");
    }
    let summary = voltrace_sim::run(
        &cfg,
        &a.output,
        &RunOptions { steps, resume },
        &CANCEL,
        |e| match e {
            Event::Start { from, resumed, .. } => {
                first = from;
                bar.set_position(from);
                if resumed && !a.quiet {
                    bar.suspend(|| eprintln!("resuming from the checkpoint at step {from}"));
                }
            }
            Event::Step(s) => {
                last = Some(*s);
                bar.set_position(s.step);
                bar.set_message(format!(
                    "t {:.0} s, w {:.2} m/s, cloud {} cells to {:.0} m, CG {}",
                    s.time, s.max_speed[2], s.cloud_cells, s.cloud_top, s.projection.iterations
                ));
            }
            Event::Frame { frame, .. } => {
                if let (Some(s), true) = (&last, a.log) {
                    bar.suspend(|| {
                        eprintln!(
                        "{frame:>6} {:>8.0} {:>7.2} {:>7.2} {:>7} {:>7.0} {:>7.0} {:>8.3} {:>4}",
                        s.time,
                        s.max_speed[0].max(s.max_speed[1]),
                        s.max_speed[2],
                        s.cloud_cells,
                        s.cloud_base,
                        s.cloud_top,
                        s.max_q_l * 1e3,
                        s.projection.iterations
                    )
                    });
                }
            }
            Event::Checkpoint { .. } => {}
        },
    );
    bar.finish_and_clear();
    let summary = summary?;
    let seconds = start.elapsed().as_secs_f64();
    let taken = summary.end_step - summary.start_step;

    if !a.quiet {
        let dims = cfg.grid.dims;
        eprintln!(
            "{} steps ({} to {}) of {}x{}x{} cells, dt {} s -> {} in {:.2} s ({:.2} steps/s)",
            taken,
            first,
            summary.end_step,
            dims[0],
            dims[1],
            dims[2],
            cfg.time.dt,
            a.output.display(),
            seconds,
            taken as f64 / seconds.max(1e-9)
        );
        if let (Some(f0), Some(f1)) = (summary.frames.first(), summary.frames.last()) {
            eprintln!(
                "frames {f0}..={f1} written ({}), ql_NNNN.npy{}",
                summary.frames.len(),
                if cfg.output.vdb { " + .vdb" } else { "" }
            );
        }
        if taken > 0 {
            eprintln!(
                "pressure: {:.1} CG iterations a step on average, at most {}, largest relative residual {:.2e} (tolerance {:.0e})",
                summary.iterations as f64 / taken as f64,
                summary.max_iterations,
                summary.max_residual,
                cfg.numerics.tolerance
            );
        }
        if taken > 0 {
            let [adv, pre, all] = summary.seconds.map(|t| t / taken as f64);
            eprintln!(
                "per step: {all:.3} s ({adv:.3} s advection, {pre:.3} s pressure, {:.3} s the rest)",
                all - adv - pre
            );
        }
        if let Some(s) = &summary.last {
            eprintln!(
                "at t = {:.0} s: max |u|, |v|, |w| = {:.2}, {:.2}, {:.2} m/s; cloud: {} cells, base {:.0} m, top {:.0} m, max q_l {:.2} g/kg",
                s.time,
                s.max_speed[0],
                s.max_speed[1],
                s.max_speed[2],
                s.cloud_cells,
                s.cloud_base,
                s.cloud_top,
                s.max_q_l * 1e3
            );
        }
    }
    if summary.interrupted {
        return Err(crate::Interrupted(format!(
            "interrupted after step {}: checkpoint written; run the same command again to resume",
            summary.end_step
        ))
        .into());
    }
    Ok(())
}
