//! Grid lookup speed: trilinear samples of a 128 x 128 x 64 grid (the benchmark cloud's
//! size), at random points and marched along rays, and a majorant DDA walk.

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use voltrace_core::{Bounds3, DenseGrid, Ray, Vec3};

fn grid() -> DenseGrid {
    let b = Bounds3::new(Vec3::ZERO, Vec3::new(1.0, 1.0, 0.5));
    DenseGrid::from_fn([128, 128, 64], b, |p| {
        ((p.x * 17.0).sin() * (p.y * 13.0).cos() + p.z).max(0.0)
    })
    .unwrap()
}

fn lookups(c: &mut Criterion) {
    let g = grid();
    let mut state = 1u32;
    let mut rnd = move || {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        state as f32 / u32::MAX as f32
    };
    let random: Vec<Vec3> = (0..65536)
        .map(|_| Vec3::new(rnd(), rnd(), 0.5 * rnd()))
        .collect();
    let mut group = c.benchmark_group("grid");
    group.throughput(Throughput::Elements(random.len() as u64));
    group.bench_function("trilinear_random", |b| {
        b.iter(|| random.iter().map(|&p| g.sample(p)).sum::<f32>())
    });
    // 256 rays along +y, 256 half-voxel steps each: the eye pass's access pattern.
    group.bench_function("trilinear_along_rays", |b| {
        b.iter(|| {
            let mut s = 0.0;
            for r in 0..256 {
                let o = Vec3::new(
                    (r % 16) as f32 / 16.0 + 0.01,
                    0.0,
                    (r / 16) as f32 / 32.0 + 0.01,
                );
                for k in 0..256 {
                    s += g.sample(o + Vec3::new(0.0, k as f32 / 256.0, 0.0));
                }
            }
            black_box(s)
        })
    });
    group.finish();
    let ray = Ray::new(
        Vec3::new(-0.1, 0.05, 0.02),
        Vec3::new(1.0, 0.8, 0.35).normalize(),
    );
    c.bench_function("majorant_dda_walk", |b| {
        b.iter(|| {
            g.majorant()
                .segments(black_box(&ray), 0.0, 3.0)
                .map(|s| s.max)
                .sum::<f32>()
        })
    });
}

criterion_group!(benches, lookups);
criterion_main!(benches);
