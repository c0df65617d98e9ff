<?xml version="1.0"?>
<!-- Surfaces (diffuse floor and sphere, a mirror sphere, a glass sphere), an area
     light, an environment map, and a homogeneous fog box floating over the floor (a
     Mitsuba medium is known by its boundary: a box touching or crossing the floor
     would leave Mitsuba's rays from the floor outside it). The camera sees the floor
     and the objects, the map only in reflections (envmap_direct.xml shows it).
     References: crates/mitsuba/tests/make_refs.py. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="48"/>
    <path value="."/>
    <integrator type="volpath">
        <integer name="max_depth" value="-1"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="45"/>
        <transform name="to_world">
            <lookat origin="0.3, -3, 3.4" target="0, 0, 0.2" up="0, 0, 1"/>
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
    <emitter type="envmap">
        <string name="filename" value="sky_128x64.exr"/>
        <float name="scale" value="0.8"/>
        <transform name="to_world">
            <rotate x="1" angle="90"/>
            <rotate z="1" angle="30"/>
        </transform>
    </emitter>
    <bsdf type="twosided" id="floor">
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.6, 0.6, 0.55"/>
        </bsdf>
    </bsdf>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="8"/>
        </transform>
        <ref id="floor"/>
    </shape>
    <shape type="sphere">
        <point name="center" x="-0.8" y="0.2" z="0.5"/>
        <float name="radius" value="0.5"/>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.8, 0.2, 0.1"/>
        </bsdf>
    </shape>
    <shape type="sphere">
        <transform name="to_world">
            <scale value="0.45"/>
            <translate x="0.6" y="0.5" z="0.45"/>
        </transform>
        <bsdf type="conductor"/>
    </shape>
    <shape type="sphere">
        <point name="center" x="0.3" y="-0.9" z="0.3"/>
        <float name="radius" value="0.3"/>
        <bsdf type="dielectric">
            <string name="int_ior" value="water"/>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.5" y="0.3"/>
            <rotate x="1" angle="180"/>
            <translate x="-0.3" y="0.2" z="2.2"/>
        </transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <float name="reflectance" value="0"/>
            </bsdf>
        </bsdf>
        <emitter type="area">
            <rgb name="radiance" value="12, 10, 8"/>
        </emitter>
    </shape>
    <shape type="cube">
        <transform name="to_world">
            <scale x="0.45" y="0.475" z="0.5"/>
            <translate x="1.15" y="-0.525" z="0.65"/>
        </transform>
        <bsdf type="null"/>
        <medium type="homogeneous" name="interior">
            <float name="albedo" value="0.9"/>
            <float name="sigma_t" value="2.5"/>
        </medium>
    </shape>
</scene>
