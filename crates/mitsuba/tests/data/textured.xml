<?xml version="1.0"?>
<!-- Textured diffuse surfaces around a fog box: a checkerboard floor (to_uv scaled
     and shifted), a sphere with a PNG bitmap (nearest, repeat), an OBJ quad with
     texture coordinates beyond [0, 1] and the same marks as a JPEG (bilinear, mirror), a
     one-sided diffuse rectangle turned away from the camera (black from behind); a
     constant sky and a sun. References: crates/mitsuba/tests/make_refs.py. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="48"/>
    <integrator type="volpath"/>
    <sensor type="perspective">
        <float name="fov" value="42"/>
        <transform name="to_world">
            <lookat origin="0.3, -4.0, 1.6" target="0, 0, 0.1" up="0, 0, 1"/>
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
        <vector name="direction" value="-0.3, 0.7, -0.8"/>
        <rgb name="irradiance" value="2.5, 2.4, 2.2"/>
    </emitter>
    <medium type="homogeneous" id="fog">
        <float name="sigma_t" value="1.2"/>
        <rgb name="albedo" value="0.85, 0.85, 0.8"/>
    </medium>
    <shape type="cube">
        <transform name="to_world">
            <scale x="0.45" y="0.4" z="0.4"/>
            <translate x="0.9" y="0.6" z="0.0"/>
        </transform>
        <bsdf type="null"/>
        <ref name="interior" id="fog"/>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale x="3" y="3"/>
            <translate z="-0.5"/>
        </transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <texture type="checkerboard" name="reflectance">
                    <rgb name="color0" value="0.8, 0.75, 0.6"/>
                    <rgb name="color1" value="0.15, 0.2, 0.35"/>
                    <transform name="to_uv">
                        <scale x="6" y="6"/>
                        <translate x="0.25"/>
                    </transform>
                </texture>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="-0.7" y="-0.2" z="0.0"/>
        <float name="radius" value="0.48"/>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="marks_16x8.png"/>
                <string name="filter_type" value="nearest"/>
            </texture>
        </bsdf>
    </shape>
    <shape type="obj">
        <string name="filename" value="textured_quad.obj"/>
        <transform name="to_world">
            <scale x="0.5" z="0.5"/>
            <translate x="0.3" y="1.3" z="0.4"/>
        </transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <texture type="bitmap" name="reflectance">
                    <string name="filename" value="marks_16x8.jpg"/>
                    <string name="wrap_mode" value="mirror"/>
                </texture>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.35" y="0.3"/>
            <rotate x="1" angle="-75"/>
            <translate x="-0.2" y="-1.1" z="-0.15"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.9, 0.9, 0.9"/>
        </bsdf>
    </shape>
</scene>
