#!/usr/bin/env python3
"""Translate a raytro scene (the JSON of `raytro scene --time T`) into a
POV-Ray 3.7 scene that renders the same image as closely as POV-Ray allows,
with the same ray-tree work, so that the two renderers can be timed fairly.

Usage:
    raytro scene --time 45.5 | python3 scene2pov.py > scene.pov
    python3 scene2pov.py scene.json [scene.pov]
    povray +Iscene.pov +W1920 +H1080 -D -A +WT2 File_Gamma=sRGB +Oout.png

What maps onto what (raytro's semantics from engine/src/tracer/*.rs):

- Camera: raytro's pinhole camera with a *vertical* field of view and the
  basis `right = sky x forward`, `up = forward x right`; written as explicit
  POV-Ray `direction`/`right`/`up` vectors (POV-Ray's own `angle` is
  horizontal). Both use the same left-handed screen mapping.
- Shading: `base * (ambient_scene * ka + sum light * kd * n.l * shadow)
  + sum light * ks * (v.r)^shininess * shadow`: POV-Ray `ambient ka` with
  `ambient_light` = the scene ambient, `diffuse kd`, `phong ks phong_size
  shininess` (Phong with the mirrored light vector, untinted, as in raytro).
- Reflection and refraction with fixed coefficients (no Fresnel):
  `reflection kr`, and `transmit kt` in the pigment (unfiltered, like raytro's
  refracted weight) with `interior { ior }`. Both renderers add the refracted
  weight to the reflected one on total internal reflection.
- Depth and cut-off: raytro traces levels 0 (primary) to MAX_DEPTH = 6 while
  the path weight stays above MIN_RAY_WEIGHT = 0.02: `max_trace_level 7`,
  `adc_bailout 0.02`.
- Sky: `background + (zenith - background) * max(dir.y, 0)`: a sky_sphere
  with a clamped `function { y }` gradient.
- Checker textures: raytro's parity of floor(x/s) + floor(y/s) + floor(z/s)
  in sphere-local space, or in the plane's (u, v) coordinates for bounded
  planes: POV-Ray's `checker` scaled and (for planes) mapped by a matrix onto
  (u, v, normal), the normal coordinate moved to the middle of a cell.
- Bounded planes (rectangles of full size `size` along u and v): `polygon`s.
- Point lights without fall-off, each also visible as a small sphere of its
  colour that casts no shadow: `light_source` plus an `emission` sphere with
  `no_shadow`.
- Fade (a brightness factor before encoding): every light, the ambient light,
  the sky and the light spheres are scaled by it, which is exact because the
  image is linear in them.
- Output: linear shading, `assumed_gamma 1.0`; write PNGs with
  `File_Gamma=sRGB` (raytro encodes to sRGB too) and no antialiasing (-A).

Known differences (the scene and the ray tree are the same; pixels are not):
- Shadows through glass: raytro multiplies a shadow ray by a sphere's
  refraction coefficient once per sphere crossed, POV-Ray by the transmit
  of each surface crossed (twice per sphere: 0.9 -> 0.81).
- raytro traces no shadow ray where a light could only add a highlight below
  1/4096 on a surface without diffuse term (glass), and skips such tiny
  highlights; POV-Ray always shadow-tests. This is work raytro saves, not a
  different image.
- Rays ended by the depth limit: raytro adds nothing; POV-Ray may return
  the background for them.
- Text overlays (`texts`) are 2D captions drawn after tracing: not rendered.
- Refractive bounded planes are thin sheets in raytro (no bending); a POV-Ray
  polygon with an interior would bend. The built-in timeline has none.
"""

import json
import math
import sys


def vec(v):
    return "<%s>" % ", ".join("%.9g" % x for x in v)


def sub(a, b):
    return [x - y for x, y in zip(a, b)]


def add(a, b):
    return [x + y for x, y in zip(a, b)]


def scale(a, s):
    return [x * s for x in a]


def dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def normalize(a):
    n = math.sqrt(dot(a, a))
    return scale(a, 1.0 / n) if n > 0 else a


def camera(cam, aspect):
    """raytro's Basis::look_at and CameraRays, as explicit POV-Ray vectors."""
    forward = normalize(sub(cam["target"], cam["eye"])) if sub(cam["target"], cam["eye"]) != [0, 0, 0] else [0, 0, 1]
    sky = normalize(cam["sky"])
    right = None
    for s in (sky, [0, 0, 1], [1, 0, 0]):
        r = cross(s, forward)
        if dot(r, r) > 1e-8:
            right = normalize(r)
            break
    right = right or [1, 0, 0]
    up = cross(forward, right)
    fov = min(max(cam["fov"], 1.0), 179.0)
    half_h = math.tan(math.radians(fov) * 0.5)
    return (
        "camera {\n  perspective\n  location %s\n  direction %s\n  right %s\n  up %s\n}\n"
        % (vec(cam["eye"]), vec(forward), vec(scale(right, 2 * half_h * aspect)), vec(scale(up, 2 * half_h)))
    )


def plane_frame(o):
    """The plane's texture axes u, v (from the JSON) and its unit normal."""
    n = normalize(o["normal"])
    return o["u"], o["v"], n


def pigment(m, obj):
    transmit = m["refraction"]
    c1 = "rgbt %s" % vec(m["color"] + [transmit])
    tex = m["texture"]
    if tex["kind"] != "checker":
        return "pigment { %s }" % c1
    c2 = "rgbt %s" % vec(m["color2"] + [transmit])
    s = max(tex["scale"], 1e-3)
    if obj["type"] == "sphere":
        # Sphere-local space: floor((p - centre) / s).
        place = "scale %.9g translate %s" % (s, vec(obj["center"]))
    else:
        # Plane coordinates (p - c).u, (p - c).v; the third coordinate (0 in
        # raytro) at half a cell along the normal, away from a cell boundary.
        u, v, n = plane_frame(obj)
        origin = sub(obj["center"], scale(n, 0.5 * s))
        rows = scale(u, s) + scale(v, s) + scale(n, s) + origin
        place = "matrix %s" % vec(rows)
    return "pigment { checker %s, %s %s }" % (c1, c2, place)


def texture(m, obj):
    finish = "ambient %.9g diffuse %.9g" % (m["ambient"], m["diffuse"])
    if m["specular"] > 0:
        finish += " phong %.9g phong_size %.9g" % (m["specular"], max(m["shininess"], 1.0))
    else:
        finish += " phong 0 specular 0"
    if m["reflection"] > 0:
        finish += " reflection { %.9g }" % min(m["reflection"], 1.0)
    out = "  texture {\n    %s\n    finish { %s }\n  }\n" % (pigment(m, obj), finish)
    if m["refraction"] > 0:
        out += "  interior { ior %.9g }\n" % max(m["ior"], 0.05)
    return out


def objects(scene):
    mats = {m["index"]: m for m in scene["materials"]}
    out = []
    for o in scene["objects"]:
        m = mats.get(o["material"])
        if m is None:
            continue
        name = "// object %d: %s, material %s\n" % (o["id"], o["type"], m["name"])
        if o["type"] == "sphere":
            shape = "sphere {\n  %s, %.9g\n" % (vec(o["center"]), max(abs(o["radius"]), 1e-6))
        elif o["type"] == "plane":
            u, v, _ = plane_frame(o)
            hu, hv = abs(o["size"][0]) * 0.5, abs(o["size"][1]) * 0.5
            c = o["center"]
            corners = [
                add(add(c, scale(u, su * hu)), scale(v, sv * hv))
                for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1), (-1, -1))
            ]
            shape = "polygon {\n  5, %s\n" % ", ".join(vec(p) for p in corners)
        else:
            raise SystemExit("unknown object type %r" % o["type"])
        out.append(name + shape + texture(m, o) + "}\n")
    return "\n".join(out)


def lights(scene, fade):
    out = []
    for l in scene["lights"]:
        color = scale(l["color"], fade)
        out.append("light_source { %s color rgb %s }\n" % (vec(l["position"]), vec(color)))
        r = abs(l.get("radius", 0.0))
        if r > 0:
            # The light seen as a small sphere of its colour: unlit, casting no shadow.
            out.append(
                "sphere { %s, %.9g pigment { rgb %s } finish { ambient 0 diffuse 0 phong 0 specular 0 emission 1 } no_shadow }\n"
                % (vec(l["position"]), r, vec(color))
            )
    return "".join(out)


def sky(scene, fade):
    bg = scale(scene["background"], fade)
    zen = scale(scene["zenith"], fade)
    return (
        "background { rgb %s }\n"
        "sky_sphere {\n  pigment {\n    function { max(0, min(y, 0.999999)) }\n"
        "    color_map { [0 rgb %s] [1 rgb %s] }\n  }\n}\n" % (vec(bg), vec(bg), vec(zen))
    )


def convert(scene, aspect=16 / 9):
    fade = min(max(scene.get("fade", 1.0), 0.0), 1.0)
    head = "// raytro scene at t = %s (shot %s), translated by scene2pov.py\n#version 3.7;\n" % (
        scene.get("t"),
        scene.get("shot", {}).get("name"),
    )
    glob = (
        "global_settings {\n  assumed_gamma 1.0\n  max_trace_level 7\n  adc_bailout 0.02\n"
        "  ambient_light rgb %s\n}\n" % vec(scale(scene["ambient"], fade))
    )
    if scene.get("texts"):
        head += "// not rendered: text overlays %s\n" % [t["text"] for t in scene["texts"]]
    return "\n".join([head, glob, camera(scene["camera"], aspect), sky(scene, fade), lights(scene, fade), objects(scene)])


def main(argv):
    aspect = 16 / 9
    args = []
    for a in argv[1:]:
        if a.startswith("--aspect="):
            w, h = a.split("=", 1)[1].split("x")
            aspect = float(w) / float(h)
        else:
            args.append(a)
    src = open(args[0]) if args else sys.stdin
    text = convert(json.load(src), aspect)
    if len(args) > 1:
        open(args[1], "w").write(text)
    else:
        sys.stdout.write(text)


if __name__ == "__main__":
    main(sys.argv)
