<?xml version="1.0"?>
<!-- Thin dielectric panes (one of water, one of bk7 at a slant) before a homogeneous
     fog box, under a constant sky and a sun, on a twosided diffuse floor.
     References: crates/mitsuba/tests/make_refs.py. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="48"/>
    <integrator type="volpath"/>
    <sensor type="perspective">
        <float name="fov" value="45"/>
        <transform name="to_world">
            <lookat origin="0.4, -4, 1.6" target="0, 0, 0.6" up="0, 0, 1"/>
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
    <emitter type="constant">
        <rgb name="radiance" value="0.5, 0.6, 0.8"/>
    </emitter>
    <emitter type="directional">
        <vector name="direction" value="0.4, 0.8, -0.6"/>
        <rgb name="irradiance" value="3"/>
    </emitter>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="8"/>
        </transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <rgb name="reflectance" value="0.4"/>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="cube">
        <transform name="to_world">
            <scale x="0.8" y="0.5" z="0.6"/>
            <translate x="0" y="0.8" z="0.7"/>
        </transform>
        <bsdf type="null"/>
        <medium type="homogeneous" name="interior">
            <float name="sigma_t" value="2"/>
            <rgb name="albedo" value="0.95, 0.9, 0.8"/>
        </medium>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.5" y="0.6"/>
            <rotate x="1" angle="90"/>
            <translate x="-0.45" y="-0.6" z="0.7"/>
        </transform>
        <bsdf type="thindielectric">
            <string name="int_ior" value="water"/>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.5" y="0.6"/>
            <rotate x="1" angle="90"/>
            <rotate z="1" angle="-50"/>
            <translate x="0.55" y="-0.6" z="0.7"/>
        </transform>
        <bsdf type="thindielectric">
            <float name="int_ior" value="2.2"/>
        </bsdf>
    </shape>
</scene>
