<?xml version="1.0"?>
<!-- An opaque diffuse sphere standing in a homogeneous fog box, its exterior medium
     the fog (as Mitsuba needs it declared), under a constant sky and a sun.
     References: crates/mitsuba/tests/make_refs.py. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="48"/>
    <integrator type="volpath"/>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0.8, -3.8, 1.6" target="0, 0, 0.1" up="0, 0, 1"/>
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
        <rgb name="radiance" value="0.4, 0.5, 0.7"/>
    </emitter>
    <emitter type="directional">
        <vector name="direction" value="-0.5, 0.7, -0.8"/>
        <rgb name="irradiance" value="3, 2.8, 2.4"/>
    </emitter>
    <medium type="homogeneous" id="fog">
        <float name="sigma_t" value="1.2"/>
        <rgb name="albedo" value="0.9, 0.88, 0.85"/>
        <phase type="hg">
            <float name="g" value="0.4"/>
        </phase>
    </medium>
    <shape type="cube">
        <transform name="to_world">
            <scale x="1.2" y="1" z="0.8"/>
        </transform>
        <bsdf type="null"/>
        <ref name="interior" id="fog"/>
    </shape>
    <shape type="sphere">
        <point name="center" x="0.2" y="0.1" z="-0.1"/>
        <float name="radius" value="0.5"/>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.8, 0.3, 0.2"/>
        </bsdf>
        <ref name="exterior" id="fog"/>
    </shape>
</scene>
