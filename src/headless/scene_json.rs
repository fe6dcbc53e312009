//! `raytro scene --time T`: the evaluated scene as JSON (schema in
//! `docs/scene-json.md`), so other renderers can check ours.

use raytro_engine::glam::Vec3;
use raytro_engine::scene::{light_id, plane_axes, Scene, Shape, Texture};
use raytro_engine::timeline::Timeline;
use raytro_synth::Song;
use serde_json::{json, Value};

/// Version of the schema; bumped on any incompatible change.
pub const SCHEMA: u32 = 1;

/// An `f32` as the JSON number that prints like it (0.1, not 0.10000000149).
fn num(x: f32) -> Value {
    format!("{x}").parse::<f64>().map_or(Value::Null, Value::from)
}

fn v(v: Vec3) -> Value {
    json!([num(v.x), num(v.y), num(v.z)])
}

/// The scene the intro shows at `t` (`intro::moment`).
pub fn scene_at(timeline: &Timeline, song: &Song, t: f32) -> Value {
    let m = crate::intro::moment(timeline, song, t);
    let s = &m.scene;
    let lights: Vec<Value> = s
        .lights
        .iter()
        .enumerate()
        .map(|(i, l)| json!({ "id": light_id(i), "position": v(l.position), "color": v(l.color), "radius": num(l.radius) }))
        .collect();
    let texts: Vec<Value> = m
        .texts
        .iter()
        .map(|t| json!({ "text": t.text, "position": [num(t.position.x), num(t.position.y)], "size": num(t.size), "color": v(t.color), "alpha": num(t.alpha) }))
        .collect();
    let shot = m.shot.map(|i| json!({ "index": i, "name": timeline.shot_name(i), "time": num(m.shot_time) }));
    json!({
        "schema": SCHEMA,
        "t": num(t),
        "duration": num(timeline.duration()),
        "shot": shot,
        "camera": {
            "eye": v(s.camera.eye), "target": v(s.camera.target), "sky": v(s.camera.sky), "fov": num(s.camera.fov),
        },
        "background": v(s.background),
        "zenith": v(s.zenith),
        "ambient": v(s.ambient),
        "fade": num(s.fade),
        "materials": materials(timeline, s),
        "objects": objects(s),
        "lights": lights,
        "texts": texts,
    })
}

/// The scene's materials, with the timeline's names for them.
fn materials(timeline: &Timeline, s: &Scene) -> Vec<Value> {
    s.materials
        .iter()
        .enumerate()
        .map(|(i, mat)| {
            let texture = match mat.texture {
                Texture::Plain => json!({ "kind": "plain" }),
                Texture::Checker { scale } => json!({ "kind": "checker", "scale": num(scale) }),
            };
            json!({
                "index": i,
                "name": timeline.materials.get(i).map(|d| timeline.str(d.name)),
                "color": v(mat.color), "color2": v(mat.color2), "texture": texture,
                "ambient": num(mat.ambient), "diffuse": num(mat.diffuse), "specular": num(mat.specular),
                "shininess": num(mat.shininess), "reflection": num(mat.reflection),
                "refraction": num(mat.refraction), "ior": num(mat.ior),
            })
        })
        .collect()
}

/// The scene's spheres and planes (a plane with its two in-plane axes).
fn objects(s: &Scene) -> Vec<Value> {
    s.objects
        .iter()
        .enumerate()
        .map(|(id, o)| match o.shape {
            Shape::Sphere { center, radius } => {
                json!({ "id": id, "type": "sphere", "center": v(center), "radius": num(radius), "material": o.material })
            }
            Shape::Plane { center, normal, size } => {
                let (u, w) = plane_axes(normal.try_normalize().unwrap_or(Vec3::Y));
                json!({
                    "id": id, "type": "plane", "center": v(center), "normal": v(normal),
                    "size": [num(size.x), num(size.y)], "u": v(u), "v": v(w), "material": o.material,
                })
            }
        })
        .collect()
}
