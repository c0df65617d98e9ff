//! Times the semi-Lagrangian advection of the three centred scalars and the three wind
//! components on an N^3 grid with a random wind, then a whole MAC state's step as the
//! simulation takes it, semi-Lagrangian against MacCormack:
//! `cargo run --release -p voltrace-sim --example advect_bench -- 64 [repeats]`.

use rand::Rng as _;
use std::time::Instant;
use voltrace_sim::advect::{
    maccormack_mac, semi_lagrangian_into, semi_lagrangian_mac, MacCormackWork, Velocity,
};
use voltrace_sim::{Domain, Field};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let n: usize = args.first().and_then(|s| s.parse().ok()).unwrap_or(64);
    let reps: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(5);
    let d = Domain {
        n: [n, n, n],
        h: 50.0,
        periodic: true,
    };
    let mut rng = voltrace_core::rng::stream(1, &[]);
    let mut random = |face, scale: f64| {
        let mut f = Field::zeros(&d, face);
        f.data
            .iter_mut()
            .for_each(|x| *x = scale * (rng.gen::<f64>() - 0.5));
        f
    };
    let (u, v, w) = (
        random(Some(0), 10.0),
        random(Some(1), 10.0),
        random(Some(2), 10.0),
    );
    let (t, q, l) = (random(None, 1.0), random(None, 1.0), random(None, 1.0));
    let vel = Velocity {
        u: &u,
        v: &v,
        w: &w,
    };
    let (mut ot, mut oq, mut ol) = (t.clone(), q.clone(), l.clone());
    let (mut ou, mut ov, mut ow) = (u.clone(), v.clone(), w.clone());
    let (clock, cpu) = (Instant::now(), cpu_seconds());
    for _ in 0..reps {
        semi_lagrangian_into(
            &d,
            &vel,
            &[&t, &q, &l],
            5.0,
            &mut [&mut ot, &mut oq, &mut ol],
        );
        semi_lagrangian_into(&d, &vel, &[&u], 5.0, &mut [&mut ou]);
        semi_lagrangian_into(&d, &vel, &[&v], 5.0, &mut [&mut ov]);
        semi_lagrangian_into(&d, &vel, &[&w], 5.0, &mut [&mut ow]);
    }
    let fast = clock.elapsed().as_secs_f64() / reps as f64;
    let fast_cpu = (cpu_seconds() - cpu) / reps as f64;
    // The reference: Field::sample for every lookup
    let (clock, cpu) = (Instant::now(), cpu_seconds());
    let mut check = 0.0f64;
    for _ in 0..reps {
        for (src, out) in [(&t, &ot), (&u, &ou)] {
            let [nx, ny, nz] = src.dims;
            for k in 0..nz {
                for j in 0..ny {
                    for i in 0..nx {
                        let p = src.position(d.h, i, j, k);
                        let x = vel.backtrace(&d, p, 5.0);
                        let a = src.sample(&d, x);
                        check = check.max((a - out.get(i, j, k)).abs());
                    }
                }
            }
        }
    }
    let reference = clock.elapsed().as_secs_f64() / reps as f64;
    let reference_cpu = (cpu_seconds() - cpu) / reps as f64;
    println!(
        "{n}^3, {} threads: all six fields {fast:.3} s ({fast_cpu:.3} s CPU); \
         reference (theta and u only, one thread) {reference:.3} s ({reference_cpu:.3} s CPU); \
         largest difference {check:.1e}",
        rayon::current_num_threads()
    );

    // A whole MAC state, as a simulation step advects it
    let mut disp = [0, 1, 2].map(|_| Field::zeros(&d, None));
    let mut work = MacCormackWork::new(&d, 3);
    let mut time_state = |maccormack: bool| {
        let (clock, cpu) = (Instant::now(), cpu_seconds());
        for _ in 0..reps {
            let centred_out = &mut [&mut ot, &mut oq, &mut ol];
            let wind_out = [&mut ou, &mut ov, &mut ow];
            if maccormack {
                let (c, w, disp, work) = (centred_out, wind_out, &mut disp, &mut work);
                maccormack_mac(&d, &vel, 5.0, &[&t, &q, &l], c, w, disp, work);
            } else {
                semi_lagrangian_mac(
                    &d,
                    &vel,
                    5.0,
                    &[&t, &q, &l],
                    centred_out,
                    wind_out,
                    &mut disp,
                );
            }
        }
        let r = reps as f64;
        (clock.elapsed().as_secs_f64() / r, (cpu_seconds() - cpu) / r)
    };
    let (sl, sl_cpu) = time_state(false);
    let (mc, mc_cpu) = time_state(true);
    println!(
        "MAC state step: semi_lagrangian {sl:.3} s ({sl_cpu:.3} s CPU), maccormack {mc:.3} s \
         ({mc_cpu:.3} s CPU): {:.2} times the wall clock, {:.2} times the CPU",
        mc / sl,
        mc_cpu / sl_cpu
    );
}

/// CPU seconds this process has used, all threads (user + system, from
/// `/proc/self/stat`; 0 where there is none).
fn cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    // Fields after the command name in parentheses: utime, stime are fields 14 and 15
    let rest = stat.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|s| s.parse::<f64>().ok()).unwrap_or(0.0);
    (ticks(11) + ticks(12)) / 100.0
}
