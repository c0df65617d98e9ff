<?xml version="1.0"?>
<!-- Media bounded by closed shapes other than cubes: a homogeneous medium filling an
     OBJ torus (a null bsdf: the mesh only bounds it, and the ray is inside between its
     entry and exit crossings, twice through the ring), and a heterogeneous .vol medium
     inside a glass sphere smaller than the volume's box (the medium exists where box
     and sphere overlap); a floor, a constant sky and a sun.
     References: crates/mitsuba/tests/make_refs.py. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="48"/>
    <integrator type="volpath"/>
    <sensor type="perspective">
        <float name="fov" value="42"/>
        <transform name="to_world">
            <lookat origin="0.6, -3.4, 2.6" target="0.1, 0, 0.45" up="0, 0, 1"/>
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
        <rgb name="radiance" value="0.45, 0.55, 0.75"/>
    </emitter>
    <emitter type="directional">
        <vector name="direction" value="-0.4, 0.6, -0.9"/>
        <rgb name="irradiance" value="2.6, 2.4, 2.1"/>
    </emitter>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="6"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.5, 0.45, 0.4"/>
        </bsdf>
    </shape>
    <shape type="obj">
        <string name="filename" value="lowpoly_torus.obj"/>
        <transform name="to_world">
            <scale value="0.7"/>
            <rotate x="1" angle="20"/>
            <translate x="-0.55" y="0.3" z="0.6"/>
        </transform>
        <bsdf type="null"/>
        <medium type="homogeneous" name="interior">
            <float name="sigma_t" value="3.0"/>
            <rgb name="albedo" value="0.8, 0.9, 0.97"/>
            <phase type="hg">
                <float name="g" value="0.3"/>
            </phase>
        </medium>
    </shape>
    <shape type="sphere">
        <point name="center" x="0.85" y="-0.35" z="0.55"/>
        <float name="radius" value="0.45"/>
        <bsdf type="dielectric">
            <float name="int_ior" value="1.33"/>
        </bsdf>
        <medium type="heterogeneous" name="interior">
            <volume type="gridvolume" name="sigma_t">
                <string name="filename" value="blob_density.vol"/>
                <transform name="to_world">
                    <scale value="1.1"/>
                    <translate x="0.3" y="-0.9" z="0.0"/>
                </transform>
            </volume>
            <float name="scale" value="9"/>
            <rgb name="albedo" value="0.95, 0.85, 0.7"/>
        </medium>
    </shape>
</scene>
