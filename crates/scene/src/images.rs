//! The image files of a render, as the scene's `[output]` says: the tone-mapped PNG
//! (with alpha, a constant backdrop taken out of the colour, so that the media stand
//! over a transparent background) and the linear EXR (RGBA, the variance when the
//! integrator estimated one, the film's layers), a window's pixels placed in the whole
//! image. The command line, the viewer and the tests write them alike.

use crate::LoadedScene;
use std::path::Path;
use voltrace_image::ImageError;
use voltrace_render::Film;

impl LoadedScene {
    /// Writes `film` (of this scene's pixel window) as the PNG, atomically; returns
    /// the exposure applied, in stops.
    pub fn write_png(&self, path: &Path, film: &Film) -> Result<f32, ImageError> {
        let [x0, y0, _, _] = self.settings.pixel_window();
        let options = voltrace_image::DisplayOptions {
            origin: [x0, y0],
            ..self.output.display_options()
        };
        let rgb: Vec<[f32; 3]> = film
            .rgb
            .iter()
            .zip(&film.alpha)
            .map(|(c, a)| match options.alpha {
                true => self.scene.without_backdrop(*c, *a).to_array(),
                false => c.to_array(),
            })
            .collect();
        voltrace_image::write_png_with(
            path,
            film.width,
            film.height,
            &rgb,
            Some(&film.alpha),
            &options,
        )
    }

    /// Writes `film` (of this scene's pixel window) as the EXR, atomically: its data
    /// window is the pixel window inside the display window of the whole image.
    pub fn write_exr(&self, path: &Path, film: &Film) -> Result<(), ImageError> {
        let [x0, y0, _, _] = self.settings.pixel_window();
        let options = voltrace_image::ExrOptions {
            position: [x0, y0],
            display: Some([self.settings.width, self.settings.height]),
            ..self.output.exr_options()
        };
        let mut variance: Vec<(String, Vec<f32>)> = Vec::new();
        if let Some(v) = &film.variance {
            for (c, name) in ["variance.R", "variance.G", "variance.B"]
                .iter()
                .enumerate()
            {
                variance.push((name.to_string(), v.iter().map(|p| p[c]).collect()));
            }
        }
        let channels: Vec<(&str, &[f32])> = variance
            .iter()
            .chain(&film.layers)
            .map(|(n, v)| (n.as_str(), v.as_slice()))
            .collect();
        voltrace_image::write_exr_with(
            path,
            film.width,
            film.height,
            &film.to_rgba(),
            &channels,
            &options,
        )
    }
}
