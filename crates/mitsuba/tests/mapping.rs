//! The mapping plugin by plugin: what each supported element becomes in voltrace's
//! scene description, and the error, with file, line and element, for what is not
//! supported.

use voltrace_scene::desc::{
    DensityDesc, FilterDesc, LightDesc, MaterialDesc, PhaseDesc, Spectrum, SurfaceDesc,
};

const SENSOR: &str = r#"<sensor type="perspective">
        <float name="fov" value="60"/>
        <transform name="to_world"><lookat origin="0, -4, 0" target="0, 0, 0" up="0, 0, 1"/></transform>
        <film type="hdrfilm"><integer name="width" value="64"/><integer name="height" value="32"/><rfilter type="box"/></film>
        <sampler type="independent"><integer name="sample_count" value="16"/></sampler>
    </sensor>"#;

/// A scene of `body` after the standard sensor (lines 1-7), in a temporary folder
/// with `files`.
fn scene(body: &str, files: &[(&str, &[u8])]) -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    for (name, bytes) in files {
        std::fs::write(dir.path().join(name), bytes).unwrap();
    }
    let path = dir.path().join("s.xml");
    std::fs::write(
        &path,
        format!("<scene version=\"3.0.0\">\n    {SENSOR}\n{body}\n</scene>\n"),
    )
    .unwrap();
    (dir, path)
}

fn read(body: &str) -> Result<voltrace_mitsuba::Imported, String> {
    let (_dir, path) = scene(body, &[]);
    voltrace_mitsuba::read(&path, &[]).map_err(|e| e.to_string())
}

fn error(body: &str) -> String {
    match read(body) {
        Ok(_) => panic!("expected an error for\n{body}"),
        Err(e) => e
            .split_once("s.xml:")
            .map(|(_, e)| e.to_owned())
            .unwrap_or(e),
    }
}

#[test]
fn the_sensor_becomes_voltraces_camera() {
    let d = read("").unwrap().desc;
    assert_eq!(
        (d.render.width, d.render.height, d.render.spp),
        (64, 32, 16)
    );
    assert_eq!(d.camera.position, Some([0.0, -4.0, 0.0]));
    let look = d.camera.look_at.unwrap();
    assert!((look[1] + 3.0).abs() < 1e-6, "{look:?}");
    assert_eq!(d.camera.up, [0.0, 0.0, 1.0]);
    // fov_axis x (the default), aspect 2: tan(fy / 2) = tan(30 degrees) / 2
    let fy = d.camera.fov.unwrap() as f64;
    assert!(
        ((fy.to_radians() / 2.0).tan() - 30f64.to_radians().tan() / 2.0).abs() < 1e-6,
        "{fy}"
    );
    assert_eq!(d.render.integrator, "path");
}

#[test]
fn a_thinlens_sensor_becomes_voltraces_thin_lens() {
    let sensor = |lens: &str| {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.xml");
        let text = SENSOR.replace("\"perspective\">", &format!("\"thinlens\">{lens}"));
        std::fs::write(
            &path,
            format!("<scene version=\"3.0.0\">\n{text}\n</scene>\n"),
        )
        .unwrap();
        voltrace_mitsuba::read(&path, &[]).map_err(|e| e.to_string())
    };
    let lens =
        r#"<float name="aperture_radius" value="0.2"/><float name="focus_distance" value="3.5"/>"#;
    let d = sensor(lens).unwrap().desc;
    assert_eq!(
        (d.camera.aperture, d.camera.focus_distance),
        (Some(0.2), Some(3.5))
    );
    // Without focus_distance Mitsuba focuses at the far clip plane (default 10^4).
    let d = sensor(r#"<float name="aperture_radius" value="0.2"/>"#)
        .unwrap()
        .desc;
    assert_eq!(d.camera.focus_distance, Some(1e4));
    let far = r#"<float name="aperture_radius" value="0.2"/><float name="far_clip" value="50"/>"#;
    assert_eq!(sensor(far).unwrap().desc.camera.focus_distance, Some(50.0));
    let e = sensor("").unwrap_err();
    assert!(
        e.contains("s.xml:2: ") && e.contains("needs <float name=\"aperture_radius\">"),
        "{e}"
    );
    let e = sensor(r#"<float name="aperture_radius" value="-1"/>"#).unwrap_err();
    assert!(
        e.contains("aperture_radius -1: must be finite and >= 0"),
        "{e}"
    );
    let e = sensor(
        r#"<float name="aperture_radius" value="0.1"/><float name="focus_distance" value="0"/>"#,
    )
    .unwrap_err();
    assert!(
        e.contains("focus_distance 0: must be finite and > 0"),
        "{e}"
    );
    // A perspective sensor has no lens.
    assert_eq!(read("").unwrap().desc.camera.aperture, None);
}

#[test]
fn emitters_become_voltraces_lights() {
    let d = read(
        r#"<emitter type="directional"><vector name="direction" value="0, 0, -2"/><rgb name="irradiance" value="1, 2, 3"/></emitter>
<emitter type="point"><point name="position" x="1" y="2" z="3"/><float name="intensity" value="5"/></emitter>
<emitter type="constant"><rgb name="radiance" value="0.5"/></emitter>"#,
    )
    .unwrap()
    .desc;
    assert_eq!(
        d.lights[0],
        LightDesc::Directional {
            direction: [0.0, 0.0, 1.0],
            irradiance: 1.0,
            color: Spectrum::Rgb([1.0, 2.0, 3.0]),
            temperature: None,
            angle: 0.0
        }
    );
    assert_eq!(
        d.lights[1],
        LightDesc::Point {
            position: [1.0, 2.0, 3.0],
            intensity: 1.0,
            color: Spectrum::Rgb([5.0; 3]),
            temperature: None
        }
    );
    assert!(matches!(
        d.lights[2],
        LightDesc::Sky {
            color: Spectrum::Rgb([0.5, 0.5, 0.5]),
            ..
        }
    ));
}

#[test]
fn an_envmap_keeps_its_frame() {
    // Mitsuba's local +y rotated to world +z, then 30 degrees about z: voltrace's up
    // [0, 0, 1] and a rotation about it.
    let d = read(
        r#"<emitter type="envmap"><string name="filename" value="sky.exr"/>
<transform name="to_world"><rotate x="1" angle="90"/><rotate z="1" angle="30"/></transform></emitter>"#,
    )
    .unwrap()
    .desc;
    let LightDesc::Envmap { up, rotation, .. } = &d.lights[0] else {
        panic!()
    };
    assert!((up[2] - 1.0).abs() < 1e-6, "{up:?}");
    // About voltrace's up: rotation_y in the map's frame, whose +y is the world's +z.
    assert!((rotation.abs() - 30.0).abs() < 1e-4, "{rotation}");
}

#[test]
fn shapes_and_bsdfs_become_surfaces() {
    let d = read(
        r#"<shape type="sphere"><transform name="to_world"><scale value="2"/><translate x="1"/></transform>
  <bsdf type="dielectric"><string name="int_ior" value="water"/></bsdf></shape>
<shape type="rectangle"><transform name="to_world"><scale x="2" y="3"/></transform>
  <bsdf type="twosided"><bsdf type="diffuse"><rgb name="reflectance" value="0.1, 0.2, 0.3"/></bsdf></bsdf></shape>
<shape type="disk"><bsdf type="twosided"><bsdf type="conductor"/></bsdf><emitter type="area"><rgb name="radiance" value="4"/></emitter></shape>
<shape type="cube"><transform name="to_world"><translate z="5"/></transform></shape>"#,
    )
    .unwrap()
    .desc;
    let SurfaceDesc::Sphere {
        center,
        radius,
        material,
        ..
    } = &d.surfaces[0]
    else {
        panic!()
    };
    assert_eq!((*center, *radius), ([1.0, 0.0, 0.0], 2.0));
    let MaterialDesc::Glass { ior: Some(ior), .. } = material else {
        panic!()
    };
    assert!((ior - 1.333 / 1.000277).abs() < 1e-5);
    let SurfaceDesc::Rectangle { u, v, material, .. } = &d.surfaces[1] else {
        panic!()
    };
    assert_eq!((*u, *v), ([2.0, 0.0, 0.0], [0.0, 3.0, 0.0]));
    assert_eq!(
        material,
        &MaterialDesc::Diffuse {
            albedo: Some(Spectrum::Rgb([0.1, 0.2, 0.3])),
            texture: None,
            one_sided: false,
        }
    );
    let SurfaceDesc::Disk {
        normal,
        emission,
        material,
        ..
    } = &d.surfaces[2]
    else {
        panic!()
    };
    assert_eq!(
        (*normal, *emission),
        ([0.0, 0.0, 1.0], Some(Spectrum::Rgb([4.0; 3])))
    );
    assert_eq!(
        material,
        &MaterialDesc::Mirror {
            albedo: Some(Spectrum::Rgb([1.0; 3])),
            texture: None,
            one_sided: false,
        }
    );
    // Mitsuba's default BSDF: diffuse 0.5, one-sided as Mitsuba's BSDFs are unless
    // wrapped in twosided.
    let SurfaceDesc::Box { min, max, material } = &d.surfaces[3] else {
        panic!()
    };
    assert_eq!((*min, *max), ([-1.0, -1.0, 4.0], [1.0, 1.0, 6.0]));
    assert_eq!(
        material,
        &MaterialDesc::Diffuse {
            albedo: Some(Spectrum::Scalar(0.5)),
            texture: None,
            one_sided: true,
        }
    );
}

#[test]
fn media_fill_their_cube() {
    let d = read(
        r#"<integrator type="volpath"><integer name="max_depth" value="3"/><integer name="rr_depth" value="9"/></integrator>
<shape type="cube"><transform name="to_world"><scale x="2" y="1" z="0.5"/></transform><bsdf type="null"/>
  <medium type="homogeneous" name="interior"><float name="sigma_t" value="3"/><float name="scale" value="2"/>
    <rgb name="albedo" value="0.9, 0.8, 0.7"/><phase type="hg"><float name="g" value="-0.3"/></phase></medium></shape>
<shape type="cube"><transform name="to_world"><rotate z="1" angle="45"/></transform><bsdf type="null"/>
  <medium type="homogeneous" name="interior"/></shape>"#,
    )
    .unwrap()
    .desc;
    assert_eq!((d.render.max_depth, d.render.rr_depth), (2, 8));
    let m = &d.media[0];
    assert_eq!(
        (m.kappa, m.albedo, &m.phase),
        (
            6.0,
            Spectrum::Rgb([0.9, 0.8, 0.7]),
            &PhaseDesc::Hg { g: -0.3 }
        )
    );
    assert_eq!(m.density, DensityDesc::Homogeneous);
    let b = m.bounds.unwrap();
    assert_eq!((b.min, b.max), ([-2.0, -1.0, -0.5], [2.0, 1.0, 0.5]));
    assert!(m.transform.is_none());
    // Rotated: a constant grid over the local box, placed by a transform; Mitsuba's
    // defaults sigma_t 1, albedo 0.75.
    let m = &d.media[1];
    assert!(matches!(m.density, DensityDesc::Constant { value, .. } if value == 1.0));
    assert_eq!((m.kappa, m.albedo), (1.0, Spectrum::Rgb([0.75; 3])));
    let r = m.transform.as_ref().unwrap().rotate.unwrap();
    assert!(
        (r.degrees - 45.0).abs() < 1e-4 && (r.axis[2] - 1.0).abs() < 1e-6,
        "{r:?}"
    );
}

/// A float32 `.vol` over the unit cube of `channels` values per voxel, voxel `i`'s
/// channel `c` `f(i, c)` (channel fastest, x fastest among voxels).
fn vol(dims: [i32; 3], channels: i32, f: impl Fn(usize, usize) -> f32) -> Vec<u8> {
    let mut bytes = b"VOL\x03".to_vec();
    for v in [1, dims[0], dims[1], dims[2], channels] {
        bytes.extend(v.to_le_bytes());
    }
    for v in [0.0f32, 0.0, 0.0, 1.0, 1.0, 1.0] {
        bytes.extend(v.to_le_bytes());
    }
    let n = (dims[0] * dims[1] * dims[2]) as usize;
    for i in 0..n {
        for c in 0..channels as usize {
            bytes.extend(f(i, c).to_le_bytes());
        }
    }
    bytes
}

#[test]
fn a_three_channel_gridvolume_albedo_is_an_rgb_albedo_grid() {
    let medium = |sigma_t: &str, albedo: &str| {
        format!(
            r#"<integrator type="volpath"/>
<medium type="heterogeneous" id="smoke">
  <volume type="gridvolume" name="sigma_t"><string name="filename" value="{sigma_t}"/></volume>
  <volume type="gridvolume" name="albedo"><string name="filename" value="{albedo}"/></volume>
</medium>
<shape type="cube"><transform name="to_world"><scale value="0.5"/><translate value="0.5, 0.5, 0.5"/></transform>
  <bsdf type="null"/><ref name="interior" id="smoke"/></shape>"#
        )
    };
    // 2 x 1 x 1 voxels: red 0.9 then 0.1, green 0.2 then 0.6, blue 0.5
    let rgb = vol([2, 1, 1], 3, |i, c| {
        [[0.9, 0.2, 0.5], [0.1, 0.6, 0.5]][i][c]
    });
    let files: [(&str, &[u8]); 4] = [
        ("d.vol", &vol([2, 1, 1], 1, |_, _| 1.0)),
        ("rgb.vol", &rgb),
        ("d3.vol", &vol([2, 1, 1], 3, |_, _| 1.0)),
        ("two.vol", &vol([2, 1, 1], 2, |_, _| 0.5)),
    ];
    let (_dir, path) = scene(&medium("d.vol", "rgb.vol"), &files);
    let d = voltrace_mitsuba::read(&path, &[]).unwrap().desc;
    let m = &d.media[0];
    assert_eq!(m.albedo, Spectrum::Scalar(1.0));
    assert!(
        matches!(&m.albedo_grid, Some(DensityDesc::Vol(f)) if f.file.ends_with("rgb.vol")),
        "{:?}",
        m.albedo_grid
    );
    // Built: per channel, trilinear between the voxel centres at x = 0.25 and 0.75
    let loaded = voltrace_mitsuba::load_with(&path, &[], |_| {}).unwrap();
    let medium0 = &loaded.scene.media[0];
    let grid = medium0.as_grid().unwrap().albedo_grid.as_ref().unwrap();
    assert_eq!(grid.channels(), 3);
    for (x, want) in [
        (0.25, [0.9, 0.2, 0.5]),
        (0.5, [0.5, 0.4, 0.5]),
        (0.75, [0.1, 0.6, 0.5]),
    ] {
        let a = medium0.albedo_at(glam::Vec3::new(x, 0.5, 0.5));
        assert!(
            (a - glam::Vec3::from(want)).abs().max_element() < 1e-6,
            "x = {x}: {a}"
        );
    }
    // A 3-channel sigma_t is an error (voltrace's extinction is grey), and so is an
    // albedo of other than 1 or 3 channels.
    for (body, want) in [
        (
            medium("d3.vol", "rgb.vol"),
            "10: <volume type=\"gridvolume\" name=\"sigma_t\">: sigma_t: a 3-channel .vol: voltrace's extinction is the same in every channel",
        ),
        (
            medium("d.vol", "two.vol"),
            "11: <volume type=\"gridvolume\" name=\"albedo\">: albedo: a 2-channel .vol: an albedo grid has one channel (grey) or three (RGB)",
        ),
    ] {
        let (_dir, path) = scene(&body, &files);
        let e = voltrace_mitsuba::read(&path, &[]).unwrap_err().to_string();
        assert!(e.contains(want), "{e}\nshould contain\n{want}");
    }
}

#[test]
fn ids_refs_and_parameters() {
    let (_dir, path) = scene(
        r#"<default name="g" value="0.2"/>
<medium type="homogeneous" id="fog"><phase type="hg"><float name="g" value="$g"/></phase></medium>
<shape type="cube"><bsdf type="null"/><ref name="interior" id="fog"/></shape>
<integrator type="volpath"/>"#,
        &[],
    );
    let d = voltrace_mitsuba::read(&path, &[("g".into(), "0.7".into())])
        .unwrap()
        .desc;
    assert_eq!(d.media[0].phase, PhaseDesc::Hg { g: 0.7 });
}

#[test]
fn what_is_not_supported_is_an_error_at_its_element() {
    let cases = [
        (r#"<shape type="serialized"/>"#, r#"8: <shape type="serialized">: shape "serialized" is not supported yet"#),
        (
            r#"<shape type="sphere"><bsdf type="principled"/></shape>"#,
            r#"8: <bsdf type="principled">: bsdf "principled" is not supported yet"#,
        ),
        (
            r#"<shape type="sphere"><bsdf type="roughconductor"><float name="alpha_u" value="0.1"/><float name="alpha_v" value="0.3"/></bsdf></shape>"#,
            r#"8: <float name="alpha_u">: anisotropic roughness (alpha_u != alpha_v) is not supported yet"#,
        ),
        (
            r#"<shape type="sphere"><bsdf type="conductor"><string name="material" value="Xx"/></bsdf></shape>"#,
            r#"8: <string name="material">: "Xx" is not one of Mitsuba's conductors (a-C, Ag, Al,"#,
        ),
        (
            r#"<shape type="sphere"><bsdf type="conductor"><string name="material" value="Au"/><float name="eta" value="2"/></bsdf></shape>"#,
            r#"8: <bsdf type="conductor">: give either (eta, k) or a material, not both"#,
        ),
        (
            r#"<shape type="sphere"><bsdf type="roughplastic"><string name="distribution" value="phong"/></bsdf></shape>"#,
            r#"8: <string name="distribution">: distribution "phong": Mitsuba's are beckmann and ggx"#,
        ),
        (
            r#"<shape type="sphere"><bsdf type="twosided"><bsdf type="dielectric"/></bsdf></shape>"#,
            r#"8: <bsdf type="dielectric">: twosided is supported around diffuse, conductor"#,
        ),
        (
            "<shape type=\"sphere\">\n<float name=\"radius\" value=\"1\"/>\n<float name=\"radiuss\" value=\"2\"/></shape>",
            r#"10: <float name="radiuss">: <shape type="sphere"> has no parameter "radiuss" in voltrace (supported: interior, to_world, flip_normals, <bsdf>, <emitter>, exterior, center, radius)"#,
        ),
        (r#"<emitter type="area"/>"#, r#"8: <emitter type="area">: an area emitter belongs inside a <shape>"#),
        (
            r#"<shape type="disk"><bsdf type="null"/><medium type="homogeneous" name="interior"/></shape>"#,
            r#"8: <medium type="homogeneous" name="interior">: a disk is not closed"#,
        ),
        (
            r#"<shape type="cube"><bsdf type="null"/><medium type="homogeneous" name="interior"><rgb name="sigma_t" value="1, 2, 3"/></medium></shape>"#,
            r#"8: <rgb name="sigma_t">: sigma_t [1.0, 2.0, 3.0]: voltrace's extinction is the same in every channel"#,
        ),
        (
            r#"<shape type="cube"><bsdf type="null"/><medium type="homogeneous" name="interior"/></shape>"#,
            r#"1: <scene>: the scene has media but no <integrator>"#,
        ),
        (r#"<integrator type="bdpt"/>"#, r#"8: <integrator type="bdpt">: integrator "bdpt" is not supported"#),
        (
            r#"<shape type="sphere"><bsdf type="conductor"/></shape><integrator type="path"><integer name="max_depth" value="4"/></integrator>"#,
            r#"8: <integer name="max_depth">: max_depth 4 with mirror or glass surfaces"#,
        ),
        (r#"<ref id="nothing"/>"#, "8: <ref id=\"nothing\">: no element has id \"nothing\""),
        (
            r#"<shape type="cube"><bsdf type="null"/><medium type="homogeneous" name="interior"/></shape>
<shape type="rectangle"><transform name="to_world"><translate z="-1"/></transform><bsdf type="twosided"><bsdf type="diffuse"/></bsdf></shape>"#,
            r#"9: <shape type="rectangle">: the shape is in or touches the box of a medium (the interior of a shape, <medium type="homogeneous" name="interior"> at line 8) without naming it as its exterior"#,
        ),
        (
            r#"<medium type="homogeneous" id="m"/><shape type="sphere"><ref name="exterior" id="m"/></shape>"#,
            r#"8: <ref name="exterior" id="m">: an exterior medium must be the interior of a shape of the scene"#,
        ),
        (
            r#"<medium type="homogeneous" id="m"/><shape type="cube"><bsdf type="null"/><ref name="interior" id="m"/></shape>
<shape type="sphere"><float name="radius" value="1.5"/><ref name="exterior" id="m"/></shape>"#,
            r#"9: <ref name="exterior" id="m">: the shape reaches outside the cube whose interior is its exterior medium"#,
        ),
        (
            r#"<medium type="homogeneous" id="m"/><shape type="cube"><bsdf type="null"/><ref name="interior" id="m"/></shape>
<shape type="rectangle"><transform name="to_world"><scale value="0.5"/></transform><bsdf type="null"/><ref name="exterior" id="m"/></shape>"#,
            r#"9: <ref name="exterior" id="m">: an exterior medium around a rectangle that rays enter"#,
        ),
        (
            r#"<emitter type="spot"><float name="cutoff_angle" value="30"/></emitter>"#,
            r#"8: <emitter type="spot">: a spot whose beam_width (22.5) is less than cutoff_angle (30)"#,
        ),
    ];
    for (body, want) in cases {
        let e = error(body);
        assert!(e.starts_with(want), "got  {e}\nwant {want}...");
    }
}

#[test]
fn a_mesh_needs_normals_mitsuba_and_voltrace_agree_on() {
    let tri = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    // Without normals: the vertex normals Mitsuba computes.
    let (_dir, path) = scene(
        r#"<shape type="obj"><string name="filename" value="t.obj"/></shape>"#,
        &[("t.obj", tri)],
    );
    let d = voltrace_mitsuba::read(&path, &[]).unwrap().desc;
    assert!(matches!(
        d.surfaces[0],
        SurfaceDesc::Mesh {
            smooth_normals: true,
            ..
        }
    ));
    let (_dir, path) = scene(
        r#"<shape type="obj"><string name="filename" value="t.obj"/><boolean name="face_normals" value="true"/></shape>"#,
        &[("t.obj", tri)],
    );
    let d = voltrace_mitsuba::read(&path, &[]).unwrap().desc;
    let SurfaceDesc::Mesh {
        file, transform, ..
    } = &d.surfaces[0]
    else {
        panic!()
    };
    assert!(
        file.ends_with("t.obj") && std::path::Path::new(file).is_absolute(),
        "{file}"
    );
    assert_eq!(
        transform.as_ref().unwrap(),
        &voltrace_scene::desc::TransformDesc::default()
    );
    assert!(matches!(
        d.surfaces[0],
        SurfaceDesc::Mesh {
            smooth_normals: false,
            ..
        }
    ));
}

#[test]
fn ply_meshes_map_as_obj_do() {
    let header = |normals: &str| {
        format!(
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
             property float z\n{normals}element face 1\nproperty list uchar int vertex_indices\n\
             end_header\n"
        )
    };
    let plain = header("") + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
    let normals = header("property float nx\nproperty float ny\nproperty float nz\n")
        + "0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n";
    let map = |shape: &str| {
        let (_dir, path) = scene(
            shape,
            &[("t.ply", plain.as_bytes()), ("n.ply", normals.as_bytes())],
        );
        voltrace_mitsuba::read(&path, &[])
            .map(|i| i.desc.surfaces)
            .map_err(|e| e.to_string())
    };
    let smooth = |surfaces: &[SurfaceDesc]| match &surfaces[0] {
        SurfaceDesc::Mesh {
            file,
            smooth_normals,
            transform,
            ..
        } => {
            assert!(std::path::Path::new(file).is_absolute(), "{file}");
            assert!(transform.is_some());
            *smooth_normals
        }
        other => panic!("{other:?}"),
    };
    let ply = |name: &str, extra: &str| {
        format!(
            r#"<shape type="ply"><string name="filename" value="{name}"/>{extra}<transform name="to_world"><scale x="2" y="1" z="1"/></transform></shape>"#
        )
    };
    // Without normals: computed (smooth) unless face_normals; with normals: the file's.
    assert!(smooth(&map(&ply("t.ply", "")).unwrap()));
    let flat = r#"<boolean name="face_normals" value="true"/>"#;
    assert!(!smooth(&map(&ply("t.ply", flat)).unwrap()));
    assert!(!smooth(&map(&ply("n.ply", "")).unwrap()));
    let e = map(&ply("n.ply", flat)).unwrap_err();
    assert!(
        e.contains("face_normals true on a mesh with normals"),
        "{e}"
    );
    let e = map(r#"<shape type="ply"/>"#).unwrap_err();
    assert!(e.contains("ply needs <string name=\"filename\">"), "{e}");
    let e = map(r#"<shape type="serialized"/>"#).unwrap_err();
    assert!(
        e.contains("(supported: sphere, rectangle, disk, cube, obj, ply)"),
        "{e}"
    );
}

#[test]
fn the_films_filter_is_box_or_gaussian() {
    let film = |rfilter: &str| {
        let body = SENSOR.replace("<rfilter type=\"box\"/>", rfilter);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.xml");
        std::fs::write(
            &path,
            format!("<scene version=\"3.0.0\">\n{body}\n</scene>"),
        )
        .unwrap();
        voltrace_mitsuba::read(&path, &[])
            .map(|i| i.desc.render.filter)
            .map_err(|e| e.to_string())
    };
    assert_eq!(film("<rfilter type=\"box\"/>"), Ok(FilterDesc::Box));
    // hdrfilm's default, and a gaussian of its own width.
    let gaussian = |stddev| {
        Ok(FilterDesc::Gaussian {
            stddev,
            radius: None,
        })
    };
    assert_eq!(film(""), gaussian(0.5));
    assert_eq!(film("<rfilter type=\"gaussian\"/>"), gaussian(0.5));
    let narrow = r#"<rfilter type="gaussian"><float name="stddev" value="0.3"/></rfilter>"#;
    assert_eq!(film(narrow), gaussian(0.3));
    let e =
        film(r#"<rfilter type="gaussian"><float name="stddev" value="0"/></rfilter>"#).unwrap_err();
    assert!(
        e.contains("f.xml:5: ") && e.contains("stddev 0: must lie in (0, 4] pixels"),
        "{e}"
    );
    let e = film(r#"<rfilter type="tent"/>"#).unwrap_err();
    assert!(
        e.contains("rfilter \"tent\" is not supported (supported: box, gaussian)"),
        "{e}"
    );
}

#[test]
fn a_build_error_names_the_element_it_came_from() {
    // Albedo above 1 passes the mapping and fails voltrace's build, at the medium.
    let (_dir, path) = scene(
        r#"<integrator type="volpath"/>
<shape type="cube"><bsdf type="null"/>
<medium type="homogeneous" name="interior"><float name="albedo" value="1.5"/></medium></shape>"#,
        &[],
    );
    let e = voltrace_mitsuba::load_with(&path, &[], |_| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("s.xml:10: <medium type=\"homogeneous\" name=\"interior\">: voltrace: medium[0].albedo: "), "{e}");
}
