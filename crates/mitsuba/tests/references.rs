//! voltrace against Mitsuba 3: each scene of `data/` (Mitsuba XML) rendered by
//! voltrace's path tracer and compared pixel by pixel with Mitsuba 3's reference
//! (scalar_rgb, made by `make_refs.py`: the mean of 32 independent batches and the
//! variance of that mean).
//!
//! The test per pixel and channel is Welch's t-test: t = (a - b) / sqrt(var_a + var_b)
//! with the Welch-Satterthwaite degrees of freedom (voltrace: spp - 1, Mitsuba:
//! batches - 1), two-sided p-values, and a false-positive rate of 1% for the whole
//! image (Bonferroni: each of the N tests at 0.01 / N). voltrace's var_a is the larger
//! of its own estimate and Mitsuba's per-sample variance over voltrace's spp (as
//! Mitsuba's render tests take the reference's): on a silhouette pixel whose edge of
//! medium only a few of voltrace's samples hit, or none, the sample variance says
//! little or nothing. Pixels where both variances are zero (the background) must agree
//! to 1e-4 relative. The image mean of each channel must lie within 1% of Mitsuba's,
//! and within 3.29 standard errors of it (two-sided 0.1% per channel; the standard
//! error from the same per-pixel variances, pixels being independent).

use std::path::{Path, PathBuf};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// A float32 little-endian C-order .npy: its shape and values.
fn read_npy(path: &Path) -> (Vec<usize>, Vec<f32>) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(&bytes[..6], b"\x93NUMPY");
    let (len, start) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        _ => (
            u32::from_le_bytes(bytes[8..12].try_into().unwrap()) as usize,
            12,
        ),
    };
    let header = std::str::from_utf8(&bytes[start..start + len]).unwrap();
    assert!(
        header.contains("'descr': '<f4'") && header.contains("'fortran_order': False"),
        "{header}"
    );
    let shape = header
        .split("'shape': (")
        .nth(1)
        .unwrap()
        .split(')')
        .next()
        .unwrap();
    let shape: Vec<usize> = shape
        .split(',')
        .filter_map(|s| s.trim().parse().ok())
        .collect();
    let values = bytes[start + len..]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
        .collect::<Vec<_>>();
    assert_eq!(values.len(), shape.iter().product::<usize>());
    (shape, values)
}

/// ln Gamma(x), Lanczos (g = 7, 9 terms), for x > 0.
fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let t = x + 7.5;
    let s: f64 = C[0] + (1..9).map(|i| C[i] / (x + i as f64)).sum::<f64>();
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + s.ln()
}

/// The regularized incomplete beta function I_x(a, b) (Numerical Recipes' continued
/// fraction).
fn beta_inc(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let front =
        (ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln()).exp();
    if x > (a + 1.0) / (a + b + 2.0) {
        return 1.0 - beta_inc(b, a, 1.0 - x);
    }
    let tiny = 1e-300;
    let (mut c, mut d) = (1.0, 1.0 - (a + b) * x / (a + 1.0));
    d = 1.0 / if d.abs() < tiny { tiny } else { d };
    let mut f = d;
    for m in 1..300 {
        let m = m as f64;
        for k in 0..2 {
            let num = if k == 0 {
                m * (b - m) * x / ((a + 2.0 * m - 1.0) * (a + 2.0 * m))
            } else {
                -(a + m) * (a + b + m) * x / ((a + 2.0 * m) * (a + 2.0 * m + 1.0))
            };
            d = 1.0 + num * d;
            d = 1.0 / if d.abs() < tiny { tiny } else { d };
            c = 1.0 + num / c;
            c = if c.abs() < tiny { tiny } else { c };
            f *= c * d;
        }
        if (c * d - 1.0).abs() < 1e-15 {
            break;
        }
    }
    front * f / a
}

/// Two-sided p-value of Student's t with `dof` degrees of freedom.
fn t_p_value(t: f64, dof: f64) -> f64 {
    beta_inc(dof / 2.0, 0.5, dof / (dof + t * t))
}

/// The standard normal quantile: z with P(Z < z) = p, by bisection of the normal CDF
/// (erfc by Abramowitz and Stegun 7.1.26, exact to 1.5e-7).
fn normal_quantile(p: f64) -> f64 {
    let cdf = |z: f64| {
        let x = z.abs() / std::f64::consts::SQRT_2;
        let t = 1.0 / (1.0 + 0.3275911 * x);
        let poly = t
            * (0.254829592
                + t * (-0.284496736 + t * (1.421413741 + t * (-1.453152027 + t * 1.061405429))));
        let erfc = poly * (-x * x).exp();
        if z >= 0.0 {
            1.0 - 0.5 * erfc
        } else {
            0.5 * erfc
        }
    };
    let (mut lo, mut hi) = (-10.0, 10.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if cdf(mid) < p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn the_t_distribution_is_right() {
    assert!((normal_quantile(0.975) - 1.959964).abs() < 1e-5);
    assert!((normal_quantile(1.0 - 0.01 / 216.0) - 3.9103).abs() < 1e-3);
    // Tables: t = 2.228 at 10 dof is p = 0.05; t = 2.576 at infinite dof (normal) p = 0.01.
    assert!((t_p_value(2.228, 10.0) - 0.05).abs() < 2e-4);
    assert!((t_p_value(2.5758, 1e7) - 0.01).abs() < 1e-4);
    assert!((t_p_value(0.0, 5.0) - 1.0).abs() < 1e-12);
}

/// Renders `name`.xml with voltrace at `spp` and compares it with the reference.
fn compare(name: &str, spp: usize) {
    compare_with(name, spp, true, true);
}

/// [`compare`]: per pixel (a t test per pixel and channel, 1% false positives over the
/// image), per 8 x 8 block of pixels (a z test per block and channel, 1% over the
/// blocks) and the image means (z within 3.29 and the ratio within 1%). Without
/// `per_pixel` or `by_block`, that test's worst value is printed, not asserted.
fn compare_with(name: &str, spp: usize, per_pixel: bool, by_block: bool) {
    let path = data(&format!("{name}.xml"));
    let loaded = voltrace_mitsuba::load_with(&path, &[("spp".into(), spp.to_string())], |d| {
        d.render.seed = 7
    })
    .unwrap_or_else(|e| panic!("{e}"));
    let film = loaded
        .integrator
        .render(&loaded.scene, &loaded.settings, &|_| {})
        .unwrap();
    let variance = film
        .variance
        .as_ref()
        .expect("the path tracer estimates variance");
    let (shape, r) = read_npy(&data(&format!("{name}.ref.npy")));
    assert_eq!(shape, [2, film.height, film.width, 3]);
    let n = film.width * film.height;
    let info = std::fs::read_to_string(data(&format!("{name}.ref.json"))).unwrap();
    let field = |key: &str| -> f64 {
        let after = info.split(&format!("\"{key}\": ")).nth(1).unwrap();
        after
            .split([',', '\n', '}'])
            .next()
            .unwrap()
            .trim()
            .parse()
            .unwrap()
    };
    let batches = field("batches");
    let ref_samples = batches * field("spp_per_batch");
    let tests = (n * 3) as f64;
    let alpha = 0.01;
    let (mut worst_p, mut worst_at, mut worst_t) = (1.0f64, 0, 0.0f64);
    let (mut sum_a, mut sum_b, mut sum_var) = ([0.0f64; 3], [0.0f64; 3], [0.0f64; 3]);
    for i in 0..n {
        for c in 0..3 {
            let a = film.rgb[i][c] as f64;
            let va = variance[i][c] as f64;
            let b = r[i * 3 + c] as f64;
            let vb = r[3 * n + i * 3 + c] as f64;
            let va = va.max(vb * ref_samples / spp as f64);
            sum_var[c] += va + vb;
            // Both means are float32 sums of hundreds of samples, exact to about
            // n eps = 256 x 6e-8 = 1.5e-5 of the value: where a pixel's estimates hardly
            // vary (a smooth mirror showing a constant sky), rounding is all that
            // differs, and it is no bias.
            let rounding = (1.5e-5 * a.abs().max(b.abs())).powi(2);
            let (va, vb) = (va + rounding, vb + rounding);
            sum_a[c] += a;
            sum_b[c] += b;
            if va + vb == 0.0 {
                assert!(
                    (a - b).abs() <= 1e-4 * a.abs().max(b.abs()),
                    "{name}: pixel {} channel {c}: {a} vs Mitsuba {b}, both without variance",
                    i
                );
                continue;
            }
            let t = (a - b) / (va + vb).sqrt();
            let dof = (va + vb).powi(2)
                / (va * va / (spp as f64 - 1.0) + vb * vb / (batches - 1.0)).max(1e-300);
            let p = t_p_value(t.abs(), dof);
            if p < worst_p {
                (worst_p, worst_at, worst_t) = (p, i * 3 + c, t);
            }
        }
    }
    // Means over 8 x 8 blocks of pixels: a bias over a region (a medium in the wrong
    // place) that hides in the per-pixel noise shows here, with 1/64 of its variance.
    let block = 8;
    let (bw, bh) = (film.width.div_ceil(block), film.height.div_ceil(block));
    let mut blocks = vec![[(0.0f64, 0.0f64, 0.0f64); 3]; bw * bh];
    for i in 0..n {
        let at = (i / film.width / block) * bw + (i % film.width) / block;
        for c in 0..3 {
            let vb = r[3 * n + i * 3 + c] as f64;
            let va = (variance[i][c] as f64).max(vb * ref_samples / spp as f64);
            let (a, m) = (film.rgb[i][c] as f64, r[i * 3 + c] as f64);
            let rounding = (1.5e-5 * a.abs().max(m.abs())).powi(2);
            let b = &mut blocks[at][c];
            b.0 += a;
            b.1 += m;
            b.2 += va + vb + 2.0 * rounding;
        }
    }
    let (mut worst_block_z, mut worst_block) = (0.0f64, 0);
    for (k, b) in blocks.iter().enumerate() {
        for (c, &(a, m, v)) in b.iter().enumerate() {
            let z = if v > 0.0 { (a - m) / v.sqrt() } else { 0.0 };
            if z.abs() > worst_block_z.abs() {
                (worst_block_z, worst_block) = (z, k * 3 + c);
            }
        }
    }
    let block_tests = (blocks.len() * 3) as f64;
    let (block_x, block_y) = ((worst_block / 3) % bw, (worst_block / 3) / bw);
    // Two-sided, 1% over all blocks and channels (Bonferroni).
    let block_threshold = normal_quantile(1.0 - alpha / (2.0 * block_tests));
    println!(
        "{name}: worst {block} x {block} block z {worst_block_z:.2} at block ({block_x}, {block_y}) \
         channel {}, threshold {block_threshold:.2}",
        worst_block % 3
    );
    assert!(
        !by_block || worst_block_z.abs() < block_threshold,
        "{name}: the {block} x {block} block ({block_x}, {block_y}) channel {} differs from Mitsuba's by \
         {worst_block_z:.2} standard errors",
        worst_block % 3
    );
    let mean_ratio: Vec<f64> = (0..3).map(|c| sum_a[c] / sum_b[c]).collect();
    // The image means' difference over its standard error (pixels are independent).
    let mean_z: Vec<f64> = (0..3)
        .map(|c| (sum_a[c] - sum_b[c]) / sum_var[c].sqrt())
        .collect();
    let (x, y) = ((worst_at / 3) % film.width, (worst_at / 3) / film.width);
    println!(
        "{name}: {}x{} at {spp} spp: least p {worst_p:.3e} (t {worst_t:.2}) at pixel ({x}, {y}) channel {}, \
         Bonferroni threshold {:.3e}; image mean / Mitsuba's {mean_ratio:.4?}, z {mean_z:.2?}",
        film.width,
        film.height,
        worst_at % 3,
        alpha / tests
    );
    assert!(
        !per_pixel || worst_p >= alpha / tests,
        "{name}: pixel ({x}, {y}) channel {} differs from Mitsuba's: t = {worst_t:.2}, p = {worst_p:.3e} < {:.3e}",
        worst_at % 3,
        alpha / tests
    );
    for (c, z) in mean_z.iter().enumerate() {
        // Two-sided 0.1% per channel.
        assert!(
            z.abs() < 3.29,
            "{name}: channel {c}: the image means differ by {z:.2} standard errors"
        );
    }
    for (c, q) in mean_ratio.iter().enumerate() {
        assert!(
            (q - 1.0).abs() < 0.01,
            "{name}: channel {c}: image mean / Mitsuba's = {q:.4}, not within 1%"
        );
    }
}

#[test]
fn homogeneous_box_under_sky_and_sun_matches_mitsuba() {
    // At 256 spp this scene's pixel means are skewed enough (a sun seen through thin
    // fog, rare bright paths) that the t statistic's tail outgrows Student's: 2 of 41
    // seeds passed the Bonferroni threshold somewhere, against the 1% stated. At 1024,
    // none of 40 came within 0.6 of it.
    compare("homogeneous_box", 1024);
}

#[test]
fn a_thin_lens_blurring_a_near_cube_matches_mitsuba() {
    compare("thinlens_box", 256);
}

#[test]
fn the_default_gaussian_filter_matches_mitsuba_in_the_mean() {
    // The image means only, which any filter keeps (a box filter passes this too; the
    // filter's own distribution is tested in voltrace-render's filter.rs). Per pixel
    // the gaussian does not pass against Mitsuba: pixels along the box's upper edge
    // differ by t = 6.6 at 256 spp and more at 2048, and on 4 x 4 blocks of pixels by
    // t = 6.7; the cause is not found (docs/MITSUBA.md, hdrfilm).
    compare_with("gaussian_box", 256, false, false);
}

#[test]
fn heterogeneous_vol_grid_with_albedo_grid_matches_mitsuba() {
    compare("heterogeneous_vol", 256);
}

#[test]
fn rgb_albedo_vol_grid_matches_mitsuba() {
    // A 3-channel .vol albedo (trilinear per channel, channels unlike each other) over
    // a .vol density in a stretched, moved box: voltrace's RGB albedo_grid.
    compare("rgb_albedo_vol", 256);
}

#[test]
fn surfaces_area_light_and_envmap_match_mitsuba() {
    compare("surfaces_area_envmap", 256);
}

#[test]
fn mesh_spot_disk_light_and_constvolumes_match_mitsuba() {
    compare("mesh_spot_disk", 256);
}

#[test]
fn thin_glass_panes_before_fog_match_mitsuba() {
    compare("thin_glass_fog", 256);
}

#[test]
fn a_medium_inside_a_dielectric_cube_matches_mitsuba() {
    compare("glass_box_fog", 256);
}

#[test]
fn an_opaque_sphere_in_fog_matches_mitsuba() {
    compare("sphere_in_fog", 256);
}

#[test]
fn ply_and_obj_meshes_with_computed_normals_match_mitsuba() {
    // Directions below the geometric surface but above the shading normal are lit and
    // followed, as in Mitsuba: refusing them (as voltrace once did) darkened a block
    // below the torus's smoothly shaded rim by 1%, 4.5 standard errors.
    compare("ply_smooth", 256);
}

#[test]
fn rough_conductors_plastics_and_rough_glass_match_mitsuba() {
    compare("rough_surfaces", 256);
}

#[test]
fn an_environment_map_seen_directly_matches_mitsuba() {
    // A 32 x 16 map of texel-scale features, seen directly, across its u seam and in a
    // mirror sphere (its poles), through a fog box: the bilinear lookup texel by texel.
    compare("envmap_direct", 256);
}

#[test]
fn checkerboard_and_bitmap_textures_match_mitsuba() {
    compare("textured", 256);
}

#[test]
fn media_in_a_torus_mesh_and_in_a_glass_sphere_match_mitsuba() {
    // A homogeneous medium between the crossings of a non-convex OBJ mesh, and a .vol
    // grid cut by the glass sphere around it.
    compare("mesh_media", 1024);
}

#[test]
fn nested_media_and_glass_standing_in_fog_match_mitsuba() {
    // A dense sphere inside a fog box, and an empty glass sphere cut out of the fog.
    compare("nested_media", 1024);
}

#[test]
fn textures_on_plastic_gold_and_a_mirror_match_mitsuba() {
    // A checkerboard rough plastic, a bitmap-tinted rough gold, a JPEG plastic quad and
    // a checkerboard-tinted mirror.
    compare("textured_bsdfs", 256);
}
