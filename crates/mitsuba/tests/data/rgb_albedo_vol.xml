<?xml version="1.0"?>
<!-- A heterogeneous medium whose albedo is a 3-channel .vol (per-voxel RGB albedo,
     trilinear per channel: red falls along x, blue rises along it, green falls with z)
     over a .vol density, stretched and moved, lit by a point and a directional light.
     References: crates/mitsuba/tests/make_refs.py. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="48"/>
    <integrator type="volpath">
        <integer name="max_depth" value="-1"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="42"/>
        <string name="fov_axis" value="x"/>
        <transform name="to_world">
            <lookat origin="0.5, -2.1, 0.9" target="0.5, 0.5, 0.4" up="0, 0, 1"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="$res"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <emitter type="point">
        <point name="position" x="-0.6" y="-0.8" z="1.4"/>
        <rgb name="intensity" value="24, 24, 24"/>
    </emitter>
    <emitter type="directional">
        <vector name="direction" value="-0.4, 0.8, -0.6"/>
        <rgb name="irradiance" value="3, 3, 3"/>
    </emitter>
    <medium type="heterogeneous" id="smoke">
        <volume type="gridvolume" name="sigma_t">
            <string name="filename" value="blob_density.vol"/>
            <transform name="to_world">
                <scale x="1.2" y="1" z="0.8"/>
                <translate x="-0.1" y="0" z="0.05"/>
            </transform>
        </volume>
        <volume type="gridvolume" name="albedo">
            <string name="filename" value="blob_albedo_rgb.vol"/>
            <transform name="to_world">
                <scale x="1.2" y="1" z="0.8"/>
                <translate x="-0.1" y="0" z="0.05"/>
            </transform>
        </volume>
        <float name="scale" value="14"/>
        <phase type="hg">
            <float name="g" value="0.3"/>
        </phase>
    </medium>
    <shape type="cube">
        <transform name="to_world">
            <scale value="0.5"/>
            <translate value="0.5, 0.5, 0.5"/>
            <scale x="1.2" y="1" z="0.8"/>
            <translate x="-0.1" y="0" z="0.05"/>
        </transform>
        <bsdf type="null"/>
        <ref name="interior" id="smoke"/>
    </shape>
</scene>
