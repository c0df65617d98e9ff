//! Grid lookup speed: trilinear samples of a 128 x 128 x 64 grid (the benchmark cloud's
//! size), at random points and marched along rays, and a majorant DDA walk; the same
//! values in the sparse brick layout (`sparse_*`), and a 1024³ sparse grid of
//! scattered spheres (2% active) sampled inside its bricks.

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use voltrace_core::grid::{SparseGrid, SparseGridBuilder};
use voltrace_core::{Bounds3, DenseGrid, Ray, Vec3};

fn grid() -> DenseGrid {
    let b = Bounds3::new(Vec3::ZERO, Vec3::new(1.0, 1.0, 0.5));
    DenseGrid::from_fn([128, 128, 64], b, |p| {
        ((p.x * 17.0).sin() * (p.y * 13.0).cos() + p.z).max(0.0)
    })
    .unwrap()
}

/// 1024³ voxels over the unit cube, five spheres of radius 101 voxels: 2% active.
fn big_sparse() -> (SparseGrid, Vec<Vec3>) {
    let n = 1024usize;
    let centres = [
        Vec3::new(300.0, 300.0, 300.0),
        Vec3::new(700.0, 350.0, 500.0),
        Vec3::new(500.0, 700.0, 300.0),
        Vec3::new(300.0, 650.0, 750.0),
        Vec3::new(750.0, 750.0, 700.0),
    ];
    let r = 101.0f32;
    let bounds = Bounds3::new(Vec3::ZERO, Vec3::ONE);
    let mut b = SparseGridBuilder::new([n; 3], bounds, 0.0, [0; 3]).unwrap();
    for c in centres {
        let lo = ((c - r - 1.0) / 8.0).floor().max(Vec3::ZERO);
        let hi = ((c + r + 1.0) / 8.0).ceil().min(Vec3::splat(128.0));
        for bz in lo.z as usize..hi.z as usize {
            for by in lo.y as usize..hi.y as usize {
                for bx in lo.x as usize..hi.x as usize {
                    let brick = b.brick_mut([bx, by, bz]).unwrap();
                    for (k, v) in brick.iter_mut().enumerate() {
                        let p = Vec3::new(
                            (bx * 8 + k % 8) as f32,
                            (by * 8 + k / 8 % 8) as f32,
                            (bz * 8 + k / 64) as f32,
                        ) + 0.5;
                        *v = v.max((1.0 - (p - c).length_squared() / (r * r)).max(0.0));
                    }
                }
            }
        }
    }
    // Random points inside the spheres' bounding cubes (most inside a brick)
    let mut state = 7u32;
    let mut rnd = move || {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        state as f32 / u32::MAX as f32
    };
    let points = (0..65536)
        .map(|i| {
            let c = centres[i % 5];
            let u = Vec3::new(rnd(), rnd(), rnd()) * 2.0 - 1.0;
            (c + u * r) / n as f32
        })
        .collect();
    (b.build().unwrap(), points)
}

fn lookups(c: &mut Criterion) {
    let g = grid();
    let s = SparseGrid::from_dense(&g).unwrap();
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
    group.bench_function("sparse_trilinear_random", |b| {
        b.iter(|| random.iter().map(|&p| s.sample(p)).sum::<f32>())
    });
    // 256 rays along +y, 256 half-voxel steps each: the eye pass's access pattern.
    let ray_origin = |r: usize| {
        Vec3::new(
            (r % 16) as f32 / 16.0 + 0.01,
            0.0,
            (r / 16) as f32 / 32.0 + 0.01,
        )
    };
    let along_rays = |f: &dyn Fn(Vec3) -> f32| {
        let mut s = 0.0;
        for r in 0..256 {
            let o = ray_origin(r);
            for k in 0..256 {
                s += f(o + Vec3::new(0.0, k as f32 / 256.0, 0.0));
            }
        }
        black_box(s)
    };
    group.bench_function("trilinear_along_rays", |b| {
        b.iter(|| along_rays(&|p| g.sample(p)))
    });
    // The same 65 536 points, 16 at a time in lattice coordinates (the eye march's form).
    let (scale, offset) = g.lattice_from_medium();
    group.bench_function("trilinear_along_rays_chunked", |b| {
        b.iter(|| {
            let mut sum = 0.0;
            for r in 0..256 {
                let o = ray_origin(r);
                for k0 in (0..256).step_by(16) {
                    let u: [[f32; 16]; 3] = std::array::from_fn(|a| {
                        std::array::from_fn(|i| {
                            let p = o + Vec3::new(0.0, (k0 + i) as f32 / 256.0, 0.0);
                            (p * scale + offset)[a]
                        })
                    });
                    let mut out = [0.0f32; 16];
                    g.sample_lattice_chunk([&u[0], &u[1], &u[2]], &mut out);
                    sum += out.iter().sum::<f32>();
                }
            }
            black_box(sum)
        })
    });
    group.bench_function("sparse_trilinear_along_rays", |b| {
        b.iter(|| along_rays(&|p| s.sample(p)))
    });
    let (big, points) = big_sparse();
    group.bench_function("sparse_1024_trilinear_random", |b| {
        b.iter(|| points.iter().map(|&p| big.sample(p)).sum::<f32>())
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
