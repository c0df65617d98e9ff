<?xml version="1.0"?>
<!-- Two low-poly meshes without normals, shaded by the vertex normals Mitsuba computes:
     a sphere as binary PLY and a torus as OBJ (quads, texture seams, a non-uniform
     scale: Mitsuba computes the normals of the placed mesh), before a homogeneous fog
     box, under a constant sky and a sun. Their diffuse is two-sided, as voltrace's:
     near a silhouette an interpolated normal can face away from the camera, where
     Mitsuba's one-sided diffuse is black. References and meshes:
     crates/mitsuba/tests/make_refs.py. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="48"/>
    <integrator type="volpath"/>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0.4, -2.7, 1.3" target="0, 0.15, 0" up="0, 0, 1"/>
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
        <rgb name="radiance" value="0.15, 0.2, 0.3"/>
    </emitter>
    <emitter type="directional">
        <vector name="direction" value="-0.85, 0.3, -0.45"/>
        <rgb name="irradiance" value="4, 3.7, 3.2"/>
    </emitter>
    <shape type="cube">
        <transform name="to_world">
            <scale x="1.3" y="0.35" z="0.7"/>
            <translate y="1.1"/>
        </transform>
        <bsdf type="null"/>
        <medium type="homogeneous" name="interior">
            <float name="sigma_t" value="1.5"/>
            <rgb name="albedo" value="0.9, 0.88, 0.85"/>
            <phase type="hg">
                <float name="g" value="0.3"/>
            </phase>
        </medium>
    </shape>
    <shape type="ply">
        <string name="filename" value="lowpoly_sphere.ply"/>
        <transform name="to_world">
            <scale value="0.5"/>
            <rotate x="1" angle="20"/>
            <translate x="-0.55" y="0" z="0"/>
        </transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <rgb name="reflectance" value="0.8, 0.3, 0.2"/>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="obj">
        <string name="filename" value="lowpoly_torus.obj"/>
        <transform name="to_world">
            <scale x="0.4" y="0.4" z="0.9"/>
            <rotate x="1" angle="-50"/>
            <translate x="0.6" y="0.05" z="-0.05"/>
        </transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <rgb name="reflectance" value="0.3, 0.7, 0.4"/>
            </bsdf>
        </bsdf>
    </shape>
</scene>
