//! Upsamples a simulated cloud: the large preset (`scenes/cumulus/large.toml`) on
//! 64 x 64 x 96 cells for STEPS steps, then its frame at 2x and 4x, with no detail
//! (`tau = 0`), a short `tau` (5 s) and the preset's default (the frame interval),
//! printing the renormalisation, the mean and the k^3 block means against the frame:
//! `cargo run --release -p voltrace-sim --example upsample_frame_check -- [steps]
//! [folder]` (from the repository root; 90 steps by default), writing the frame and
//! the upsampled ones as `.npy` into `folder` if given.

use std::path::Path;
use std::time::Instant;
use voltrace_sim::{upsample, SimConfig, Simulation, UpsampleParams};

fn main() {
    let steps: u64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(90);
    let out = std::env::args().nth(2).map(std::path::PathBuf::from);
    let mut cfg =
        SimConfig::load(Path::new("scenes/cumulus/large.toml")).expect("the large preset");
    cfg.grid.dims = [64, 64, 96];
    let mut sim = Simulation::new(&cfg).expect("set-up");
    let start = Instant::now();
    for _ in 0..steps {
        sim.step().expect("step");
    }
    println!("{steps} steps in {:.1} s", start.elapsed().as_secs_f64());
    let q = sim.cloud_water();
    let s = sim.state();
    let cloudy = q.data.iter().filter(|&&x| x > 0.0).count();
    let tau = cfg.upsample_time();
    println!(
        "{cloudy} cloudy cells, max q_l {:.3e}, default tau {tau} s",
        q.max_abs()
    );
    let write = |name: &str, f: &voltrace_sim::Field| {
        if let Some(dir) = &out {
            let data: Vec<f32> = f.data.iter().map(|&x| x as f32).collect();
            voltrace_core::grid::npy::write(&dir.join(name), f.dims, &data).expect("write");
        }
    };
    write("ql.npy", &q);
    let mean = q.sum() / q.data.len() as f64;
    let [nx, ny, _] = q.dims;
    for (factor, time) in [(2, 0.0), (2, 5.0), (2, tau), (4, 0.0), (4, tau)] {
        let params = UpsampleParams {
            factor,
            time,
            seed: cfg.atmosphere.seed,
        };
        let start = Instant::now();
        let fine = upsample(sim.domain(), &s.u, &s.v, &s.w, &q, &params).expect("upsample");
        let seconds = start.elapsed().as_secs_f64();
        write(&format!("ql_x{factor}_tau{time}.npy"), &fine.field);
        // Block means against the frame, relative to the frame's RMS
        let f = &fine.field;
        let mut blocks = vec![0.0; q.data.len()];
        for kk in 0..f.dims[2] {
            for jj in 0..f.dims[1] {
                for ii in 0..f.dims[0] {
                    let b = ((kk / factor) * ny + jj / factor) * nx + ii / factor;
                    blocks[b] += f.get(ii, jj, kk);
                }
            }
        }
        let cells = (factor * factor * factor) as f64;
        let (mut err, mut norm) = (0.0, 0.0);
        for (b, c) in blocks.iter().zip(&q.data) {
            err += (b / cells - c).powi(2);
            norm += c * c;
        }
        let fine_mean = f.sum() / f.data.len() as f64;
        let min = f.data.iter().copied().fold(f64::INFINITY, f64::min);
        println!(
            "x{factor} tau {time} s: {seconds:.2} s; turbulent speed up to {:.2} m/s, \
             displacement up to {:.1} m; renormalised by {:.6}; mean off by {:.1e}; \
             block means off by {:.4} (RMS, relative); min {min:e}",
            fine.max_turbulent_speed,
            fine.max_displacement,
            fine.renormalised,
            (fine_mean - mean).abs() / mean,
            (err / norm).sqrt()
        );
    }
}
