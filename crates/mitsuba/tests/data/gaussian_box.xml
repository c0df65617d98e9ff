<?xml version="1.0"?>
<!-- The reconstruction filter: the homogeneous box of homogeneous_box.xml and a small
     dense cube with sharp edges, through hdrfilm's default gaussian filter (stddev 0.5
     pixels, radius 2), the image's border the constant sky.
     References: crates/mitsuba/tests/make_refs.py. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="48"/>
    <integrator type="volpath">
        <integer name="max_depth" value="-1"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="38"/>
        <transform name="to_world">
            <lookat origin="2.5, -3.5, 1.8" target="0.1, 0, 0" up="0, 0, 1"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="$res"/>
        </film>
    </sensor>
    <emitter type="constant">
        <rgb name="radiance" value="0.3, 0.4, 0.6"/>
    </emitter>
    <emitter type="directional">
        <vector name="direction" value="-1, 0.6, -0.8"/>
        <rgb name="irradiance" value="3, 2.8, 2.5"/>
    </emitter>
    <shape type="cube">
        <transform name="to_world">
            <scale x="1" y="0.6" z="0.8"/>
            <translate z="0.1"/>
        </transform>
        <bsdf type="null"/>
        <medium type="homogeneous" name="interior">
            <rgb name="albedo" value="0.95, 0.8, 0.6"/>
            <float name="sigma_t" value="1.5"/>
            <float name="scale" value="1.2"/>
            <phase type="hg">
                <float name="g" value="0.5"/>
            </phase>
        </medium>
    </shape>
    <shape type="cube">
        <transform name="to_world">
            <scale value="0.18"/>
            <translate x="1.4" y="-1.9" z="1.0"/>
        </transform>
        <bsdf type="null"/>
        <medium type="homogeneous" name="interior">
            <rgb name="albedo" value="0.5, 0.7, 0.9"/>
            <float name="sigma_t" value="12"/>
            <phase type="isotropic"/>
        </medium>
    </shape>
</scene>
