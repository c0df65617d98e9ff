//! Building an environment map's sampling distributions (2048 x 1024, the size of a
//! typical HDRI), and drawing samples from it.

use criterion::{criterion_group, criterion_main, Criterion};
use glam::{Quat, Vec3};
use std::hint::black_box;
use voltrace_media::Envmap;

/// A sky gradient with a sun blob.
fn sky(width: usize) -> Vec<f32> {
    let height = width / 2;
    let mut rgb = Vec::with_capacity(width * height * 3);
    for y in 0..height {
        for x in 0..width {
            let v = y as f32 / height as f32;
            let (dx, dy) = (
                x as f32 - 0.3 * width as f32,
                y as f32 - 0.2 * height as f32,
            );
            let sun = if dx * dx + dy * dy < 9.0 { 5e4 } else { 0.0 };
            rgb.extend([0.3 * (1.0 - v) + sun, 0.5 * (1.0 - v) + sun, 1.0 - v + sun]);
        }
    }
    rgb
}

fn envmap(c: &mut Criterion) {
    let rgb = sky(2048);
    c.bench_function("envmap_build_2048x1024", |b| {
        b.iter(|| Envmap::new(2048, 1024, black_box(&rgb), 1.0, Quat::IDENTITY).unwrap())
    });
    let map = Envmap::new(2048, 1024, &rgb, 1.0, Quat::IDENTITY).unwrap();
    c.bench_function("envmap_sample_pdf", |b| {
        let mut u = 0.0f32;
        b.iter(|| {
            u = (u + 0.618_034).fract();
            let s = map.sample([u, 1.0 - u]).unwrap();
            black_box(map.pdf(s.wi) + map.radiance(Vec3::Z).x)
        })
    });
}

criterion_group!(benches, envmap);

fn stages(c: &mut Criterion) {
    let f: Vec<f32> = (0..2048 * 1024).map(|i| (i % 977) as f32 * 0.01).collect();
    c.bench_function("distribution2d_2048x1024", |b| {
        b.iter(|| voltrace_core::distribution::Distribution2D::new(black_box(&f), 2048, 1024))
    });
}
criterion_group!(more, stages);
criterion_main!(benches, more);
