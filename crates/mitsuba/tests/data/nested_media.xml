<?xml version="1.0"?>
<!-- Nested media and glass standing in a medium: a fog box holds a sphere of a
     denser, coloured medium (the sphere's exterior is the fog, its interior the dense
     medium) and an empty glass sphere (exterior the fog, vacuum inside), above a
     floor, under a constant sky and a sun. References: crates/mitsuba/tests/make_refs.py. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="48"/>
    <integrator type="volpath"/>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0.7, -3.9, 1.9" target="0, 0, 0.6" up="0, 0, 1"/>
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
        <rgb name="radiance" value="0.5, 0.55, 0.7"/>
    </emitter>
    <emitter type="directional">
        <vector name="direction" value="0.5, 0.6, -0.8"/>
        <rgb name="irradiance" value="2.5, 2.3, 2.0"/>
    </emitter>
    <medium type="homogeneous" id="fog">
        <float name="sigma_t" value="0.8"/>
        <rgb name="albedo" value="0.95, 0.95, 0.93"/>
        <phase type="hg">
            <float name="g" value="0.2"/>
        </phase>
    </medium>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="6"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.45, 0.5, 0.4"/>
        </bsdf>
    </shape>
    <shape type="cube">
        <transform name="to_world">
            <scale x="1.3" y="0.9" z="0.65"/>
            <translate z="0.75"/>
        </transform>
        <bsdf type="null"/>
        <ref name="interior" id="fog"/>
    </shape>
    <shape type="sphere">
        <point name="center" x="-0.5" y="0" z="0.7"/>
        <float name="radius" value="0.42"/>
        <bsdf type="null"/>
        <medium type="homogeneous" name="interior">
            <float name="sigma_t" value="5"/>
            <rgb name="albedo" value="0.95, 0.6, 0.3"/>
        </medium>
        <ref name="exterior" id="fog"/>
    </shape>
    <shape type="sphere">
        <point name="center" x="0.55" y="-0.1" z="0.7"/>
        <float name="radius" value="0.4"/>
        <bsdf type="dielectric">
            <float name="int_ior" value="1.5"/>
        </bsdf>
        <ref name="exterior" id="fog"/>
    </shape>
</scene>
