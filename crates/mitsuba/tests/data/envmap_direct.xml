<?xml version="1.0"?>
<!-- A small, sharp environment map (32 x 16 texels of texel-scale features) seen
     directly, across its u seam, and in a mirror sphere (conductor, material none)
     that shows its poles, with a homogeneous fog box in front: voltrace's bilinear
     lookup against Mitsuba's, texel by texel. References:
     crates/mitsuba/tests/make_refs.py. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="48"/>
    <integrator type="volpath">
        <integer name="max_depth" value="-1"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="70"/>
        <transform name="to_world">
            <lookat origin="0, -4, 0.9" target="0, 0, 1.1" up="0, 0, 1"/>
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
        <string name="filename" value="envmap_sharp_32x16.exr"/>
        <float name="scale" value="0.9"/>
        <transform name="to_world">
            <rotate x="1" angle="90"/>
            <rotate z="1" angle="12"/>
        </transform>
    </emitter>
    <shape type="sphere">
        <point name="center" x="0.5" y="0" z="0.8"/>
        <float name="radius" value="0.9"/>
        <bsdf type="conductor">
            <string name="material" value="none"/>
        </bsdf>
    </shape>
    <shape type="cube">
        <transform name="to_world">
            <scale x="0.7" y="0.35" z="0.6"/>
            <translate x="-0.9" y="-1.8" z="0.5"/>
        </transform>
        <bsdf type="null"/>
        <medium type="homogeneous" name="interior">
            <rgb name="albedo" value="0.9, 0.85, 0.8"/>
            <float name="sigma_t" value="1.2"/>
        </medium>
    </shape>
</scene>
