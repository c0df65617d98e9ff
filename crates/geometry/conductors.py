#!/usr/bin/env python3
"""Writes src/conductors.rs: the complex indices of refraction (eta, k) of the
conductors Mitsuba 3 names (`<string name="material" value="Au"/>`), as its RGB
variants use them (its spectral tables integrated to linear sRGB, out-of-gamut
values clamped at 0).

    pip install mitsuba==3.9.1 && python3 crates/geometry/conductors.py
"""
import os
import mitsuba as mi

NAMES = ("a-C Ag Al AlAs AlSb Au Be Cr CsI Cu Cu2O CuO d-C Hg HgTe Ir K Li MgO Mo "
         "Na_palik Nb Ni_palik Rh Se Se-e SiC SnTe Ta Te Te-e ThF4 TiC TiN TiO2 TiO2-e "
         "VC V_palik VN W").split()


def main():
    mi.set_variant("scalar_rgb")
    rows = []
    for name in NAMES:
        p = mi.traverse(mi.load_dict({"type": "conductor", "material": name}))
        eta, k = (list(p[key]) for key in ("eta.value", "k.value"))
        rows.append((name, eta, k))
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "src", "conductors.rs")
    f3 = lambda v: "Vec3::new(" + ", ".join("%.6g" % max(x, 0.0) + ("" if "." in "%.6g" % max(x, 0.0) or "e" in "%.6g" % max(x, 0.0) else ".0") for x in v) + ")"
    with open(out, "w") as f:
        f.write("//! Named conductors: complex indices of refraction eta + i k per RGB channel, as\n")
        f.write("//! Mitsuba 3.9.1's RGB variants take them from its spectral tables (written by\n")
        f.write("//! `crates/geometry/conductors.py`; do not edit by hand).\n\n")
        f.write("use glam::Vec3;\nuse voltrace_core::Rgb;\n\n")
        f.write("/// Every named conductor: (name, eta, k).\n")
        f.write("pub const CONDUCTORS: &[(&str, Rgb, Rgb)] = &[\n")
        for name, eta, k in rows:
            f.write(f'    ("{name}", {f3(eta)}, {f3(k)}),\n')
        f.write("];\n\n")
        f.write("/// The (eta, k) of a named conductor (`\"Au\"`, `\"Cu\"`, ...).\n")
        f.write("pub fn named_conductor(name: &str) -> Option<(Rgb, Rgb)> {\n")
        f.write("    CONDUCTORS\n        .iter()\n        .find(|(n, _, _)| *n == name)\n        .map(|&(_, eta, k)| (eta, k))\n}\n")


if __name__ == "__main__":
    main()
