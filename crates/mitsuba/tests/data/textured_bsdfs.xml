<?xml version="1.0"?>
<!-- Textures on BSDFs other than diffuse: a rough plastic sphere whose diffuse
     reflectance is a checkerboard (ggx), a rough gold sphere whose specular reflectance
     is a PNG bitmap, a smooth plastic OBJ quad with the JPEG marks as its diffuse
     reflectance, and a mirror rectangle tinted by a checkerboard; a floor and a fog
     box, a constant sky and a sun. References: crates/mitsuba/tests/make_refs.py. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="48"/>
    <integrator type="volpath"/>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0.3, -4.0, 1.7" target="0, 0, 0.1" up="0, 0, 1"/>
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
        <rgb name="radiance" value="0.45, 0.5, 0.6"/>
    </emitter>
    <emitter type="directional">
        <vector name="direction" value="-0.5, 0.7, -0.7"/>
        <rgb name="irradiance" value="3, 2.8, 2.5"/>
    </emitter>
    <shape type="rectangle">
        <transform name="to_world">
            <scale x="3" y="3"/>
            <translate z="-0.5"/>
        </transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <rgb name="reflectance" value="0.5, 0.5, 0.45"/>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="-0.75" y="0" z="0"/>
        <float name="radius" value="0.45"/>
        <bsdf type="roughplastic">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.15"/>
            <texture type="checkerboard" name="diffuse_reflectance">
                <rgb name="color0" value="0.85, 0.25, 0.1"/>
                <rgb name="color1" value="0.1, 0.35, 0.8"/>
                <transform name="to_uv">
                    <scale x="6" y="4"/>
                </transform>
            </texture>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="0.35" y="-0.2" z="0"/>
        <float name="radius" value="0.45"/>
        <bsdf type="roughconductor">
            <string name="material" value="Au"/>
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.2"/>
            <texture type="bitmap" name="specular_reflectance">
                <string name="filename" value="marks_16x8.png"/>
                <string name="filter_type" value="nearest"/>
            </texture>
        </bsdf>
    </shape>
    <shape type="obj">
        <string name="filename" value="textured_quad.obj"/>
        <transform name="to_world">
            <scale x="0.5" z="0.5"/>
            <translate x="-0.2" y="1.2" z="0.3"/>
        </transform>
        <bsdf type="plastic">
            <texture type="bitmap" name="diffuse_reflectance">
                <string name="filename" value="marks_16x8.jpg"/>
            </texture>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.35" y="0.3"/>
            <rotate x="1" angle="80"/>
            <translate x="1.2" y="0.6" z="-0.15"/>
        </transform>
        <bsdf type="conductor">
            <texture type="checkerboard" name="specular_reflectance">
                <rgb name="color0" value="0.9, 0.9, 0.3"/>
                <rgb name="color1" value="0.3, 0.8, 0.9"/>
                <transform name="to_uv">
                    <scale x="3" y="3"/>
                </transform>
            </texture>
        </bsdf>
    </shape>
    <shape type="cube">
        <transform name="to_world">
            <scale x="0.5" y="0.4" z="0.35"/>
            <translate x="1.1" y="1.1" z="0.2"/>
        </transform>
        <bsdf type="null"/>
        <medium type="homogeneous" name="interior">
            <float name="sigma_t" value="1.5"/>
            <rgb name="albedo" value="0.9, 0.9, 0.85"/>
        </medium>
    </shape>
</scene>
