<?xml version="1.0"?>
<!-- An OBJ mesh (a closed block, one-sided diffuse, face normals), a hard-edged spot light, a disk
     area light, and a heterogeneous medium whose sigma_t and RGB albedo are
     constvolumes (over the unit cube under their to_world, inside a larger cube),
     seen by a 64 x 40 film with fov_axis "smaller".
     References: crates/mitsuba/tests/make_refs.py. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="64"/>
    <default name="h" value="40"/>
    <integrator type="volpath"/>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <string name="fov_axis" value="smaller"/>
        <transform name="to_world">
            <lookat origin="-1.5, -4.5, 2.5" target="0.2, 0, 0.5" up="0, 0, 1"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="$h"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <emitter type="spot">
        <transform name="to_world">
            <lookat origin="1.2, -1.5, 3" target="0, 0, 0" up="0, 0, 1"/>
        </transform>
        <float name="cutoff_angle" value="28"/>
        <float name="beam_width" value="28"/>
        <rgb name="intensity" value="30, 28, 24"/>
    </emitter>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="6"/>
        </transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <rgb name="reflectance" value="0.5, 0.55, 0.6"/>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="obj">
        <string name="filename" value="block.obj"/>
        <boolean name="face_normals" value="true"/>
        <transform name="to_world">
            <scale x="0.5" y="0.3" z="0.6"/>
            <rotate z="1" angle="35"/>
            <translate x="0.6" y="0.3" z="0.6"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.2, 0.6, 0.3"/>
        </bsdf>
    </shape>
    <shape type="disk">
        <transform name="to_world">
            <scale value="0.35"/>
            <rotate y="1" angle="150"/>
            <translate x="-1.2" y="0.8" z="1.8"/>
        </transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <float name="reflectance" value="0"/>
            </bsdf>
        </bsdf>
        <emitter type="area">
            <rgb name="radiance" value="6, 7, 9"/>
        </emitter>
    </shape>
    <shape type="cube">
        <transform name="to_world">
            <scale value="0.7"/>
            <translate x="-0.5" y="-0.6" z="0.85"/>
        </transform>
        <bsdf type="null"/>
        <medium type="heterogeneous" name="interior">
            <volume type="constvolume" name="sigma_t">
                <float name="value" value="2"/>
                <transform name="to_world">
                    <scale x="1" y="1.2" z="0.9"/>
                    <translate x="-1.0" y="-1.2" z="0.3"/>
                </transform>
            </volume>
            <volume type="constvolume" name="albedo">
                <rgb name="value" value="0.9, 0.6, 0.95"/>
            </volume>
            <float name="scale" value="1.5"/>
            <phase type="hg">
                <float name="g" value="-0.2"/>
            </phase>
        </medium>
    </shape>
</scene>
