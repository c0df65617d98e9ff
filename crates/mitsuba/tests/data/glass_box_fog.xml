<?xml version="1.0"?>
<!-- A homogeneous medium inside a dielectric cube (a fog in water), on a
     twosided diffuse floor under a constant sky and an area light: light reaches the
     medium only by refraction through the cube's faces in both renderers.
     References: crates/mitsuba/tests/make_refs.py. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="48"/>
    <integrator type="volpath"/>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="1.2, -3.6, 2.0" target="0, 0, 0.55" up="0, 0, 1"/>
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
        <rgb name="radiance" value="0.6, 0.7, 0.9"/>
    </emitter>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="8"/>
        </transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <rgb name="reflectance" value="0.45, 0.4, 0.35"/>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.6" y="0.4"/>
            <rotate x="1" angle="180"/>
            <translate x="-1.0" y="0.5" z="2.5"/>
        </transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <float name="reflectance" value="0"/>
            </bsdf>
        </bsdf>
        <emitter type="area">
            <rgb name="radiance" value="10, 9, 7"/>
        </emitter>
    </shape>
    <shape type="cube">
        <transform name="to_world">
            <scale x="0.5" y="0.5" z="0.5"/>
            <translate z="0.6"/>
        </transform>
        <bsdf type="dielectric">
            <string name="int_ior" value="water"/>
        </bsdf>
        <medium type="homogeneous" name="interior">
            <float name="sigma_t" value="2.5"/>
            <rgb name="albedo" value="0.9, 0.95, 0.99"/>
            <phase type="hg">
                <float name="g" value="0.3"/>
            </phase>
        </medium>
    </shape>
</scene>
