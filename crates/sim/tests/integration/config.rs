//! Set-up files: the presets load; every mistake is reported as
//! `file:line: key: what is wrong` (unknown keys then list the known ones).

use std::path::Path;
use voltrace_sim::{Advection, HeatSourceKind, Lateral, SimConfig};

fn err(text: &str) -> String {
    SimConfig::from_toml(text, Path::new("set.toml"))
        .unwrap_err()
        .to_string()
}

const GRID: &str = "[grid]\ndims = [8, 8, 8]\ncell_size = 100.0\n";

#[test]
fn presets_load() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/cumulus");
    let paper = SimConfig::load(&root.join("paper.toml")).unwrap();
    assert_eq!(paper.grid.dims, [10, 10, 20]);
    assert_eq!(paper.numerics.advection, Advection::Upwind);
    let large = SimConfig::load(&root.join("large.toml")).unwrap();
    assert_eq!(large.numerics.advection, Advection::SemiLagrangian);
    assert_eq!(large.heat_source.kind, HeatSourceKind::Random);
    assert_eq!(large.grid.lateral, Lateral::Periodic);
}

#[test]
fn mistakes_are_located() {
    let cases: &[(&str, &str)] = &[
        // Unknown keys, at any depth
        (
            "[grid]\ndims = [8, 8, 8]\ncell_size = 100.0\ncellsize = 3\n",
            "set.toml:4: grid.cellsize: unknown field `cellsize`",
        ),
        (
            "[grid]\ndims = [8, 8, 8]\ncell_size = 100.0\n[physics]\nfriction = 3\n",
            "set.toml:5: physics.friction: unknown field `friction`",
        ),
        // Wrong types and names
        (
            "[grid]\ndims = [8, 8]\ncell_size = 100.0\n",
            "set.toml:2: grid.dims: invalid length 2, expected an array of length 3",
        ),
        (
            "[grid]\ndims = [8, 8, 8]\ncell_size = 100.0\n[numerics]\nadvection = \"forward\"\n",
            "set.toml:5: numerics.advection: unknown variant `forward`, expected one of `semi_lagrangian`, `upwind`, `maccormack`",
        ),
        // Bad values
        (
            "[grid]\ndims = [8, 1, 8]\ncell_size = 100.0\n",
            "set.toml:2: grid.dims[1]: 1: at least 2 cells",
        ),
        (
            "[grid]\ndims = [8, 8, 8]\ncell_size = 0\n",
            "set.toml:3: grid.cell_size: 0: must be a positive number",
        ),
        (
            "[grid]\ndims = [8, 8, 8]\ncell_size = 100.0\n[heat_source]\ntype = \"hot_spot\"\nrate = 0.1\n",
            "set.toml:4: heat_source.radius: a hot_spot needs a radius (m)",
        ),
        (
            "[grid]\ndims = [8, 8, 8]\ncell_size = 100.0\n[heat_source]\ntype = \"hot_spot\"\nradius = -5\n",
            "set.toml:6: heat_source.radius: -5: must be a positive number",
        ),
        (
            "[grid]\ndims = [8, 8, 8]\ncell_size = 100.0\n[atmosphere]\ntheta = [[0, 300], [0, 299]]\n",
            "set.toml:5: atmosphere.theta[1]: z = 0: heights must increase",
        ),
        (
            "[grid]\ndims = [8, 8, 8]\ncell_size = 100.0\n[atmosphere]\nq_s_bottom = 0.002\nq_s_top = 0.02\n",
            "set.toml:6: atmosphere.q_s_top: 0.02: saturation falls with height, so q_s_top must not exceed q_s_bottom (0.002)",
        ),
        (
            "[grid]\ndims = [8, 8, 8]\ncell_size = 100.0\n[numerics]\ntolerance = 2\n",
            "set.toml:5: numerics.tolerance: 2: must lie in (0, 1)",
        ),
        (
            "[grid]\ndims = [8, 8, 8]\ncell_size = 100.0\n[output]\nframe_every = 0\n",
            "set.toml:5: output.frame_every: 0: at least 1",
        ),
        (
            "[grid]\ndims = [8, 8, 8]\ncell_size = 100.0\n[output]\nupsample = 3\n",
            "set.toml:5: output.upsample: 3: must be 1 (off), 2 or 4",
        ),
        (
            "[grid]\ndims = [8, 8, 8]\ncell_size = 100.0\n[output]\nupsample = 2\nupsample_time = -1\n",
            "set.toml:6: output.upsample_time: -1: must be a number >= 0",
        ),
        // Missing table
        ("[time]\ndt = 1\n", "set.toml:1: missing field `grid`"),
    ];
    for (text, want) in cases {
        let got = err(text);
        assert!(
            got.starts_with(want),
            "for:\n{text}\ngot:  {got}\nwant: {want}"
        );
    }
    // A good file with every table
    let ok = format!(
        "{GRID}[time]\ndt = 2\nsteps = 10\n[atmosphere]\ntheta = [[0, 300], [800, 301]]\n\
         [heat_source]\ntype = \"random\"\nrate = 0.01\nscale = 250\nseed = 4\n\
         [physics]\nfriction_time = inf\n[numerics]\npressure_solver = \"jacobi\"\n[output]\nvdb = true\n"
    );
    let cfg = SimConfig::from_toml(&ok, Path::new("ok.toml")).unwrap();
    assert_eq!(cfg.time.steps, 10);
    assert!(cfg.physics.friction_time.is_infinite());
    assert!(cfg.output.vdb);
}

#[test]
fn upsampling_is_counted_in_the_memory_budget() {
    // A grid the simulation fits in (320 bytes a cell) but whose 4x frames do not
    // (another 56 + 64 * 12 bytes a cell)
    let (budget, _) = voltrace_core::limits::memory_budget().unwrap();
    let n = ((budget / 600) as f64).cbrt() as usize;
    let mut cfg = SimConfig::new([n, n, n], 100.0);
    assert_eq!(cfg.validate(), Ok(()));
    cfg.output.upsample = 4;
    let (key, message) = cfg.validate().unwrap_err();
    assert_eq!(key, "output.upsample");
    assert!(message.contains("upsampled cells"), "{message}");
}
