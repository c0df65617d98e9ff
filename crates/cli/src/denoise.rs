//! `voltrace render --denoise`: Intel Open Image Denoise (its `RayTracing` filter, HDR)
//! over a path render, guided by the albedo and normal layers
//! ([`voltrace_render::guides`]). Built only with the cargo feature `denoise`, which
//! links the OpenImageDenoise 1.4 library (`OIDN_DIR` names its install root, with the
//! library in `OIDN_DIR/lib`; docs/GUIDE.md, "Denoising"); without it the flag is an
//! error that says so, before any work.

use anyhow::Result;
use voltrace_render::{Film, RenderSettings, Scene};

/// Checks `--denoise` before any work: the feature is built in and the integrator
/// renders noise (`path`).
pub fn check(integrator: &str) -> Result<()> {
    if !cfg!(feature = "denoise") {
        anyhow::bail!(
            "--denoise: this voltrace was built without Intel Open Image Denoise; build it \
             with `cargo build --release --features denoise` (or `cargo install --path \
             crates/cli --features denoise`) and OIDN_DIR naming an OpenImageDenoise 1.4 \
             install (docs/GUIDE.md, \"Denoising\")"
        );
    }
    if integrator != "path" {
        anyhow::bail!(
            "--denoise applies to path renders (--integrator path); {integrator} is noise-free"
        );
    }
    Ok(())
}

/// Replaces the film's colour by the denoised colour and keeps the noisy one as the
/// EXR layer `noisy.R/G/B`.
#[cfg(feature = "denoise")]
pub fn denoise(film: &mut Film, scene: &Scene, settings: &RenderSettings) -> Result<()> {
    use voltrace_core::Rgb;
    let (albedo, normal) = voltrace_render::guides(scene, settings);
    let flat = |v: &[Rgb]| -> Vec<f32> { v.iter().flat_map(|c| c.to_array()).collect() };
    let (color, albedo, normal) = (flat(&film.rgb), flat(&albedo), flat(&normal));
    let mut out = vec![0.0f32; color.len()];
    // The filter, on the CPU device
    let device = oidn::Device::new();
    oidn::RayTracing::new(&device)
        .hdr(true)
        .srgb(false)
        .albedo_normal(&albedo, &normal)
        .image_dimensions(film.width, film.height)
        .filter(&color, &mut out)
        .map_err(|e| anyhow::anyhow!("denoising failed: {e:?}"))?;
    if let Err((e, message)) = device.get_error() {
        anyhow::bail!("denoising failed: {e:?}: {message}");
    }
    // The noisy colour stays in the EXR
    for (c, name) in ["noisy.R", "noisy.G", "noisy.B"].iter().enumerate() {
        let plane = film.rgb.iter().map(|p| p[c]).collect();
        film.layers.retain(|(k, _)| k != name);
        film.layers.push((name.to_string(), plane));
    }
    for (p, v) in film.rgb.iter_mut().zip(out.chunks_exact(3)) {
        *p = Rgb::new(v[0], v[1], v[2]);
    }
    Ok(())
}

/// Without the feature there is nothing to call: [`check`] refused the flag.
#[cfg(not(feature = "denoise"))]
pub fn denoise(_film: &mut Film, _scene: &Scene, _settings: &RenderSettings) -> Result<()> {
    check("path")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_flag_is_checked_before_any_work() {
        let e = check("p1").unwrap_err().to_string();
        if cfg!(feature = "denoise") {
            assert!(e.contains("applies to path renders"), "{e}");
            assert!(check("path").is_ok());
        } else {
            assert!(e.contains("built without Intel Open Image Denoise"), "{e}");
            assert!(e.contains("--features denoise"), "{e}");
            let e = check("path").unwrap_err().to_string();
            assert!(e.contains("built without"), "{e}");
        }
    }
}
