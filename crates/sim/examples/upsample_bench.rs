//! Times the wavelet-turbulence upsampling of one frame (`voltrace_sim::upsample`) of
//! NX x NY x NZ cells with a random wind and a random cloud-water field, at 2x and 4x,
//! the best of `repeats` runs each:
//! `cargo run --release -p voltrace-sim --example upsample_bench -- 64 64 96 [repeats]`.

use rand::Rng as _;
use std::time::Instant;
use voltrace_sim::{upsample, Domain, Field, UpsampleParams};

fn main() {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|s| s.parse().ok())
        .collect();
    let n = [
        args.first().copied().unwrap_or(64),
        args.get(1).copied().unwrap_or(64),
        args.get(2).copied().unwrap_or(96),
    ];
    let reps = args.get(3).copied().unwrap_or(3).max(1);
    let d = Domain {
        n,
        h: 50.0,
        periodic: true,
    };
    let mut rng = voltrace_core::rng::stream(1, &[]);
    // Uniform in [-scale / 2, scale / 2], cut at `floor`
    let mut random = |face, scale: f64, floor: f64| {
        let mut f = Field::zeros(&d, face);
        f.data
            .iter_mut()
            .for_each(|x| *x = (scale * (rng.gen::<f64>() - 0.5)).max(floor));
        f
    };
    let (u, v, w) = (
        random(Some(0), 10.0, f64::NEG_INFINITY),
        random(Some(1), 10.0, f64::NEG_INFINITY),
        random(Some(2), 10.0, f64::NEG_INFINITY),
    );
    // Cloud water in half the cells, up to 2 g/kg
    let q_l = random(None, 4e-3, 0.0);
    println!(
        "{} x {} x {} cells, {} threads",
        n[0],
        n[1],
        n[2],
        rayon::current_num_threads()
    );
    for factor in [2, 4] {
        let params = UpsampleParams {
            factor,
            time: 30.0,
            seed: 1,
        };
        let mut best = f64::INFINITY;
        let mut cells = 0;
        for _ in 0..reps {
            let start = Instant::now();
            let fine = upsample(&d, &u, &v, &w, &q_l, &params).expect("upsample");
            best = best.min(start.elapsed().as_secs_f64());
            cells = fine.field.data.len();
        }
        println!(
            "x{factor}: {cells} fine cells in {best:.3} s ({:.1} ns a fine cell)",
            best * 1e9 / cells as f64
        );
    }
}
