//! The `p1_*` keys of `[render]` as the P1 integrator (diffusion with exact low
//! orders).

use crate::desc::RenderDesc;
use crate::error::{SceneError, Source};
use voltrace_render::{Integrator, P1Options, RenderError, P1};

/// The P1 integrator of `[render]`'s `p1_*` keys; [`P1::new`] checks their ranges.
pub(crate) fn p1_integrator(r: &RenderDesc, src: &Source) -> Result<Integrator, SceneError> {
    let options = P1Options {
        sigma_floor: r.p1_sigma_floor,
        exact_orders: r.p1_exact_orders,
        directions: r.p1_directions,
        diffusion: r.p1_diffusion,
        delta_scaling: r.p1_delta_scaling,
        flux_limiter: r.p1_flux_limiter,
        series_order: r.p1_series_order,
        solver: r.p1_solver,
        tolerance: r.p1_tolerance,
        max_iterations: r.p1_max_iterations,
        grid_scale: r.p1_grid_scale,
        resolution: r.p1_resolution,
        budget: r.p1_budget,
    };
    P1::new(options).map(Integrator::P1).map_err(|e| match e {
        RenderError::Settings { key, message } => src.error(key, message),
        other => src.error("render.integrator", other.to_string()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::build::tests::{desc_of, source, MINIMAL};
    use voltrace_render::{FluxLimiter, P1Solver};

    fn p1_of(keys: &str) -> Result<P1Options, String> {
        let t = format!("{MINIMAL}[render]\nintegrator = \"p1\"\n{keys}\n");
        match p1_integrator(&desc_of(&t).render, &source(&t)) {
            Ok(Integrator::P1(p)) => Ok(*p.options()),
            Ok(other) => panic!("{other:?}"),
            Err(e) => Err(e.to_string()),
        }
    }

    #[test]
    fn defaults_and_scene_values() {
        let d = P1Options::default();
        let p = p1_of("").unwrap();
        assert_eq!(
            (p.exact_orders, p.directions, p.diffusion),
            (d.exact_orders, d.directions, d.diffusion)
        );
        assert_eq!(
            (p.solver, p.flux_limiter),
            (P1Solver::Multigrid, FluxLimiter::Sum)
        );
        let p = p1_of("p1_solver = \"cg\"\np1_flux_limiter = \"levermore_pomraning\"\np1_tolerance = 1e-3\np1_resolution = [8, 8, 4]\np1_series_order = 3").unwrap();
        assert_eq!(
            (p.solver, p.flux_limiter),
            (P1Solver::ConjugateGradient, FluxLimiter::LevermorePomraning)
        );
        assert_eq!(
            (p.tolerance, p.resolution, p.series_order),
            (1e-3, Some([8, 8, 4]), Some(3))
        );
    }

    #[test]
    fn out_of_range_keys_name_their_key_and_line() {
        for (keys, want) in [
            (
                "p1_tolerance = 2.0",
                "s.toml:6: render.p1_tolerance: 2: must lie in (0, 1)",
            ),
            (
                "p1_max_iterations = 0",
                "s.toml:6: render.p1_max_iterations: 0: must lie in 1..=1000000",
            ),
            (
                "p1_grid_scale = 5.0",
                "s.toml:6: render.p1_grid_scale: 5: must lie in (0, 4]",
            ),
            (
                "p1_series_order = 0",
                "s.toml:6: render.p1_series_order: 0: must lie in 1..=200",
            ),
            (
                "p1_sigma_floor = 0.0",
                "s.toml:6: render.p1_sigma_floor: 0: must lie in (0, 10000]",
            ),
            (
                "p1_exact_orders = 4",
                "s.toml:6: render.p1_exact_orders: 4: must be 1, 2 or 3",
            ),
            (
                "p1_directions = 2",
                "s.toml:6: render.p1_directions: 2: must lie in 4..=4096",
            ),
            (
                "p1_resolution = [1, 8, 8]",
                "s.toml:6: render.p1_resolution: [1, 8, 8]: each must lie in 2..=2048",
            ),
            (
                "p1_exact_orders = 1\np1_diffusion = false",
                "s.toml:7: render.p1_diffusion: false needs p1_exact_orders = 2 or 3",
            ),
        ] {
            let e = p1_of(keys).unwrap_err();
            assert!(e.starts_with(want), "{keys}: {e}");
        }
    }

    #[test]
    fn unknown_solver_and_limiter_names_are_parse_errors() {
        let t = format!("{MINIMAL}[render]\np1_solver = \"jacobi\"\n");
        let e = crate::parse(&t, "s.toml".as_ref()).unwrap_err().to_string();
        assert_eq!(e, "s.toml:5: render.p1_solver: unknown variant `jacobi`, expected one of `cg`, `mg`, `sor`");
        let t = format!("{MINIMAL}[render]\np1_flux_limiter = \"minmod\"\n");
        let e = crate::parse(&t, "s.toml".as_ref()).unwrap_err().to_string();
        assert_eq!(e, "s.toml:5: render.p1_flux_limiter: unknown variant `minmod`, expected one of `none`, `levermore_pomraning`, `sum`");
    }
}
