<?xml version="1.0"?>
<!-- Rough and coated surfaces around a fog box: a rough gold sphere (ggx), a rough
     plastic sphere (beckmann, nonlinear), a smooth plastic sphere, a rough glass
     sphere (ggx, water) in front of the fog, a smooth copper mirror given by eta and k
     (twosided, on a rectangle) and a rough aluminium floor (twosided); a constant sky
     and a sun. References: crates/mitsuba/tests/make_refs.py. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="48"/>
    <integrator type="volpath"/>
    <sensor type="perspective">
        <float name="fov" value="45"/>
        <transform name="to_world">
            <lookat origin="0.4, -4.2, 1.9" target="0, 0, 0.2" up="0, 0, 1"/>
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
        <vector name="direction" value="-0.4, 0.6, -0.7"/>
        <rgb name="irradiance" value="3, 2.8, 2.5"/>
    </emitter>
    <medium type="homogeneous" id="fog">
        <float name="sigma_t" value="1.5"/>
        <rgb name="albedo" value="0.85, 0.85, 0.8"/>
        <phase type="hg">
            <float name="g" value="0.3"/>
        </phase>
    </medium>
    <shape type="cube">
        <transform name="to_world">
            <scale x="0.6" y="0.5" z="0.45"/>
            <translate x="0.1" y="0.9" z="0.15"/>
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
            <bsdf type="roughconductor">
                <string name="material" value="Al"/>
                <float name="alpha" value="0.35"/>
                <rgb name="specular_reflectance" value="0.6, 0.6, 0.6"/>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.7" y="0.5"/>
            <rotate x="1" angle="90"/>
            <rotate z="1" angle="-25"/>
            <translate x="-1.2" y="1.4" z="0.2"/>
        </transform>
        <bsdf type="twosided">
            <bsdf type="conductor">
                <rgb name="eta" value="0.2, 0.92, 1.1"/>
                <rgb name="k" value="3.9, 2.45, 2.14"/>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="-1.05" y="-0.1" z="-0.09"/>
        <float name="radius" value="0.4"/>
        <bsdf type="roughconductor">
            <string name="material" value="Au"/>
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.2"/>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="1.1" y="0.0" z="-0.14"/>
        <float name="radius" value="0.35"/>
        <bsdf type="roughplastic">
            <rgb name="diffuse_reflectance" value="0.1, 0.3, 0.8"/>
            <float name="alpha" value="0.15"/>
            <boolean name="nonlinear" value="true"/>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="0.25" y="-0.6" z="-0.24"/>
        <float name="radius" value="0.25"/>
        <bsdf type="plastic">
            <rgb name="diffuse_reflectance" value="0.8, 0.2, 0.1"/>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="-0.3" y="-0.9" z="0.35"/>
        <float name="radius" value="0.3"/>
        <bsdf type="roughdielectric">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.25"/>
            <string name="int_ior" value="water"/>
        </bsdf>
    </shape>
</scene>
