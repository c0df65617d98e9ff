import mitsuba as mi, numpy as np, json
mi.set_variant("scalar_rgb")
def ev(d, wi_cam, wo_light):
    b = mi.load_dict(d)
    si = mi.SurfaceInteraction3f()
    si.n = [0,0,1]; si.sh_frame = mi.Frame3f([0,0,1]); si.wi = wi_cam
    ctx = mi.BSDFContext()
    v = b.eval(ctx, si, wo_light)
    p = b.pdf(ctx, si, wo_light)
    return list(v), float(p)
def nrm(v): v=np.array(v,float); return list(v/np.linalg.norm(v))
a = nrm([0.3,0.2,0.9]); b = nrm([-0.6,0.1,0.5]); c = nrm([0.2,-0.1,-0.8])
for d in [dict(type='roughconductor', distribution='ggx', alpha=0.3, material='none'),
          dict(type='roughconductor', distribution='beckmann', alpha=0.3, material='Au'),
          dict(type='roughdielectric', distribution='ggx', alpha=0.3, int_ior=1.5, ext_ior=1.0),
          dict(type='roughdielectric', distribution='beckmann', alpha=0.4, int_ior=1.33, ext_ior=1.0),
          dict(type='plastic', diffuse_reflectance={'type':'rgb','value':[0.8,0.4,0.1]}, int_ior=1.49, ext_ior=1.0),
          dict(type='roughplastic', distribution='ggx', alpha=0.3, diffuse_reflectance={'type':'rgb','value':[0.2,0.5,0.9]}, int_ior=1.5, ext_ior=1.0, nonlinear=True),
          dict(type='roughplastic', distribution='beckmann', alpha=0.2, diffuse_reflectance={'type':'rgb','value':[1,1,1]}, specular_reflectance={'type':'rgb','value':[0.7,0.7,0.7]}, int_ior=1.6, ext_ior=1.0)]:
    out = [ev(d, a, b), ev(d, b, a)]
    if d['type']=='roughdielectric': out += [ev(d, a, c), ev(d, c, a)]
    print(d['type'], d.get('distribution'), out)
