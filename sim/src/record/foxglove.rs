//! Builders for the Foxglove JSON messages a [`Recorder`](super::Recorder)
//! writes: times, poses, frame transforms and the scene entities that draw
//! a robot's colliders.
//!
//! Foxglove has no capsule primitive, so a capsule `from`–`to` of radius `r`
//! is drawn as a cylinder (centre at the midpoint, its z axis along
//! `to - from`, size `2r × 2r × |to - from|`) capped by two spheres of
//! diameter `2r` at the ends. A sphere collider is a sphere of diameter
//! `2r`. All primitives are in the link frame `{robot}/{link}`.

use crate::robot::{Link, Shape};
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use serde_json::{Value, json};

/// Nanoseconds since the recording's epoch, from seconds (rounded).
/// Callers check `time_s` is finite and non-negative first.
pub fn nanos(time_s: f64) -> u64 {
    (time_s * 1e9).round() as u64
}

/// Foxglove `time`: `{"sec": .., "nsec": ..}`.
pub fn time(ns: u64) -> Value {
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

pub fn vector3(v: &Vector3<f64>) -> Value {
    json!({"x": v.x, "y": v.y, "z": v.z})
}

pub fn quaternion(q: &UnitQuaternion<f64>) -> Value {
    json!({"x": q.i, "y": q.j, "z": q.k, "w": q.w})
}

pub fn pose(iso: &Isometry3<f64>) -> Value {
    json!({"position": vector3(&iso.translation.vector), "orientation": quaternion(&iso.rotation)})
}

pub fn color(c: [f32; 4]) -> Value {
    json!({"r": c[0], "g": c[1], "b": c[2], "a": c[3]})
}

/// One `foxglove.FrameTransform`: `child` posed in `parent`.
pub fn frame_transform(ns: u64, parent: &str, child: &str, iso: &Isometry3<f64>) -> Value {
    json!({
        "timestamp": time(ns),
        "parent_frame_id": parent,
        "child_frame_id": child,
        "translation": vector3(&iso.translation.vector),
        "rotation": quaternion(&iso.rotation),
    })
}

/// An empty `foxglove.SceneEntity`; callers fill the primitive arrays.
/// `lifetime` is zero (kept until replaced).
pub fn entity(ns: u64, frame_id: &str, id: &str, frame_locked: bool) -> Value {
    json!({
        "timestamp": time(ns), "frame_id": frame_id, "id": id,
        "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": frame_locked,
        "metadata": [], "arrows": [], "cubes": [], "spheres": [], "cylinders": [],
        "lines": [], "triangles": [], "texts": [], "models": [],
    })
}

fn push(entity: &mut Value, field: &str, primitive: Value) {
    if let Some(list) = entity.get_mut(field).and_then(Value::as_array_mut) {
        list.push(primitive);
    }
}

fn sphere(center: &Vector3<f64>, radius: f64, rgba: [f32; 4]) -> Value {
    let d = 2.0 * radius;
    json!({
        "pose": pose(&Isometry3::translation(center.x, center.y, center.z)),
        "size": {"x": d, "y": d, "z": d},
        "color": color(rgba),
    })
}

/// Rotation taking +z onto `dir` (any unit vector); exact for antiparallel.
fn z_onto(dir: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(&Vector3::z(), dir).unwrap_or_else(|| {
        // Only fails for dir ≈ -z: a half turn about x.
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
    })
}

/// The entity drawing `link`'s colliders in its own frame `frame_id`.
pub fn link_entity(ns: u64, frame_id: &str, link: &Link, rgba: [f32; 4]) -> Value {
    let mut e = entity(ns, frame_id, frame_id, true);
    for geom in &link.geoms {
        match &geom.shape {
            Shape::Sphere { center, radius } => {
                push(
                    &mut e,
                    "spheres",
                    sphere(&Vector3::from(*center), *radius, rgba),
                );
            }
            Shape::Capsule { from, to, radius } => {
                let (a, b) = (Vector3::from(*from), Vector3::from(*to));
                let axis = b - a;
                let len = axis.norm();
                push(&mut e, "spheres", sphere(&a, *radius, rgba));
                if len > 0.0 {
                    push(&mut e, "spheres", sphere(&b, *radius, rgba));
                    let mid = (a + b) * 0.5;
                    let iso = Isometry3::from_parts(mid.into(), z_onto(&(axis / len)));
                    let d = 2.0 * radius;
                    push(
                        &mut e,
                        "cylinders",
                        json!({
                            "pose": pose(&iso), "size": {"x": d, "y": d, "z": len},
                            "bottom_scale": 1.0, "top_scale": 1.0, "color": color(rgba),
                        }),
                    );
                }
            }
        }
    }
    e
}

/// A flat cube on the fixed frame: the top face is the plane z = 0.
pub fn ground_entity(ns: u64, frame_id: &str, side_m: f64, thickness_m: f64) -> Value {
    let mut e = entity(ns, frame_id, "ground", false);
    let center = Isometry3::translation(0.0, 0.0, -0.5 * thickness_m);
    push(
        &mut e,
        "cubes",
        json!({
            "pose": pose(&center),
            "size": {"x": side_m, "y": side_m, "z": thickness_m},
            "color": color([0.55, 0.55, 0.55, 1.0]),
        }),
    );
    e
}

/// A `foxglove.Log` at level INFO (2) from process `name`.
pub fn log(ns: u64, name: &str, text: &str) -> Value {
    json!({
        "timestamp": time(ns), "level": 2, "message": text,
        "name": name, "file": "", "line": 0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn z_onto_maps_z_to_dir() {
        for d in [
            Vector3::z(),
            -Vector3::z(),
            Vector3::x(),
            Vector3::new(1.0, 2.0, -3.0),
        ] {
            let d = d.normalize();
            let r = z_onto(&d) * Vector3::z();
            assert!((r - d).norm() < 1e-12, "{d:?} -> {r:?}");
        }
    }

    #[test]
    fn time_splits_seconds() {
        assert_eq!(time(nanos(1.25)), json!({"sec": 1, "nsec": 250_000_000}));
    }
}
