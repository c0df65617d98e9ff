<?xml version="1.0"?>
<!-- A heterogeneous medium from .vol grids (density and per-voxel albedo), rotated,
     lit by a point and a directional light. References: crates/mitsuba/tests/make_refs.py. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="48"/>
    <integrator type="volpathmis">
        <integer name="max_depth" value="-1"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="45"/>
        <string name="fov_axis" value="y"/>
        <transform name="to_world">
            <lookat origin="0.6, -2.0, 1.2" target="0.5, 0.5, 0.4" up="0, 0, 1"/>
        </transform>
        <sampler type="stratified">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="$res"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <emitter type="point">
        <point name="position" x="1.6" y="-0.4" z="1.5"/>
        <rgb name="intensity" value="30, 26, 22"/>
    </emitter>
    <emitter type="directional">
        <vector name="direction" value="0.3, 1, -0.5"/>
        <float name="irradiance" value="4"/>
    </emitter>
    <medium type="heterogeneous" id="smoke">
        <volume type="gridvolume" name="sigma_t">
            <string name="filename" value="blob_density.vol"/>
            <transform name="to_world">
                <scale x="1" y="1" z="0.8"/>
                <rotate z="1" angle="25"/>
                <translate x="0.2" y="0.1" z="0.0"/>
            </transform>
        </volume>
        <volume type="gridvolume" name="albedo">
            <string name="filename" value="blob_albedo.vol"/>
            <transform name="to_world">
                <scale x="1" y="1" z="0.8"/>
                <rotate z="1" angle="25"/>
                <translate x="0.2" y="0.1" z="0.0"/>
            </transform>
        </volume>
        <float name="scale" value="16"/>
        <phase type="isotropic"/>
    </medium>
    <shape type="cube">
        <transform name="to_world">
            <scale value="0.5"/>
            <translate value="0.5, 0.5, 0.5"/>
            <scale x="1" y="1" z="0.8"/>
            <rotate z="1" angle="25"/>
            <translate x="0.2" y="0.1" z="0.0"/>
        </transform>
        <bsdf type="null"/>
        <ref name="interior" id="smoke"/>
    </shape>
</scene>
