use super::*;
use glam::Vec3;

fn floor() -> Plane {
    Plane::through(Vec3::new(0.0, -1.0, 0.0), Vec3::Y)
}

fn camera() -> (Mat4, Mat4) {
    let view = Mat4::look_at_rh(Vec3::new(0.5, 1.5, 6.0), Vec3::new(0.0, -0.5, 0.0), Vec3::Y);
    (view, Mat4::perspective_infinite_reverse_rh(1.0, 16.0 / 9.0, 0.1))
}

fn ndc(m: Mat4, p: Vec3) -> Vec3 {
    let c = m * p.extend(1.0);
    c.truncate() / c.w
}

#[test]
fn the_reflection_fixes_the_plane_and_is_its_own_inverse() {
    let p = Plane::through(Vec3::new(1.0, 2.0, 3.0), Vec3::new(0.3, 1.0, -0.2));
    let r = reflection(&p);
    assert!((r.determinant() + 1.0).abs() < 1e-5);
    assert!((r * r).abs_diff_eq(Mat4::IDENTITY, 1e-5));
    let on = Vec3::new(1.0, 2.0, 3.0);
    assert!(r.transform_point3(on).abs_diff_eq(on, 1e-5));
    let above = on + p.normal * 0.7;
    assert!(r.transform_point3(above).abs_diff_eq(on - p.normal * 0.7, 1e-5));
}

#[test]
fn the_mirrored_camera_sees_the_mirror_image_where_the_real_camera_would() {
    let (view, proj) = camera();
    let m = mirror(view, proj, &floor(), Vec3::ZERO);
    let r = reflection(&floor());
    for p in [Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 1.0, -2.0), Vec3::new(-0.5, -0.5, 1.0)] {
        let seen = ndc(m.view_proj, p);
        let image = ndc(proj * view, r.transform_point3(p));
        assert!((seen.x - image.x).abs() < 1e-4 && (seen.y - image.y).abs() < 1e-4, "{p}: {seen} vs {image}");
    }
    // The eye is mirrored too (for shading), 2·2.5 m below its height above the floor.
    assert!(m.eye.abs_diff_eq(Vec3::new(0.5, -3.5, 6.0), 1e-4), "{}", m.eye);
}

#[test]
fn the_oblique_near_plane_is_the_reflector() {
    let (view, proj) = camera();
    let m = mirror(view, proj, &floor(), Vec3::ZERO);
    // On the plane: depth 1 (the near plane in reverse-Z).
    assert!((ndc(m.view_proj, Vec3::new(0.3, -1.0, 0.5)).z - 1.0).abs() < 1e-4);
    // Above the plane: kept, between the far (0) and near (1) planes.
    for p in [Vec3::new(0.0, -0.5, 0.0), Vec3::new(0.0, 1.0, -3.0), Vec3::new(2.0, 4.0, -40.0)] {
        let z = ndc(m.view_proj, p).z;
        assert!(z > 0.0 && z < 1.0, "{p}: {z}");
    }
    // Below the plane: clipped (depth beyond the near plane).
    for p in [Vec3::new(0.0, -1.2, 0.0), Vec3::new(1.0, -3.0, -5.0)] {
        let c = m.view_proj * p.extend(1.0);
        assert!(c.z > c.w, "{p}: z {} w {}", c.z, c.w);
    }
    // The control: without the oblique plane, the point below the floor is inside the frustum.
    let plain = proj * view * reflection(&floor());
    let c = plain * Vec3::new(0.0, -1.2, 0.0).extend(1.0);
    assert!(c.z <= c.w && c.z >= 0.0, "{c}");
}

#[test]
fn the_oblique_plane_works_relative_to_a_shading_origin() {
    let (view, proj) = camera();
    let origin = Vec3::new(100.0, 0.0, -50.0);
    let view_rel = view * Mat4::from_translation(origin);
    let m = mirror(view_rel, proj, &floor(), origin);
    let a = ndc(mirror(view, proj, &floor(), Vec3::ZERO).view_proj, Vec3::new(0.0, 0.5, 0.0));
    let b = ndc(m.view_proj, Vec3::new(0.0, 0.5, 0.0) - origin);
    assert!(a.abs_diff_eq(b, 1e-3), "{a} {b}");
}

#[test]
fn facing_and_view_tests() {
    let (view, proj) = camera();
    assert!(faces(&floor(), Vec3::new(0.0, 1.5, 6.0), 1e-3));
    assert!(!faces(&floor(), Vec3::new(0.0, -1.0, 6.0), 1e-3), "edge-on");
    assert!(!faces(&floor(), Vec3::new(0.0, -2.0, 6.0), 1e-3), "from behind");
    let floor_box = Aabb { min: Vec3::new(-5.0, -1.0, -5.0), max: Vec3::new(5.0, -1.0, 5.0) };
    assert!(floor_box.may_be_in_view(proj * view));
    let behind = Aabb { min: Vec3::new(-5.0, -1.0, 20.0), max: Vec3::new(5.0, -1.0, 30.0) };
    assert!(!behind.may_be_in_view(proj * view));
}

#[test]
fn the_room_floor_is_a_planar_reflector_and_curved_props_are_not() {
    let room = crate::scene::builtin::room();
    let found = find_reflectors(&room);
    let names: Vec<&str> = found.iter().map(|r| room.instances[r.instance].node.as_str()).collect();
    assert!(names.contains(&"builtin:floor"), "{names:?}");
    let f = found.iter().find(|r| room.instances[r.instance].node == "builtin:floor").unwrap();
    assert!(f.plane.normal.abs_diff_eq(Vec3::Y, 1e-5), "{:?}", f.plane);
    // Curved (sphere, torus) and rough surfaces are not.
    for not in ["chrome_sphere", "torus"] {
        assert!(!names.iter().any(|n| n.contains(not)), "{names:?}");
    }
    // The control: a rough copy of the floor's material drops it.
    let mut rough = room.clone();
    let mat = rough.meshes[rough.instances[f.instance].mesh].material;
    rough.materials[mat].roughness_factor = 0.9;
    assert!(!find_reflectors(&rough).iter().any(|r| r.instance == f.instance));
}

#[test]
fn a_bent_primitive_is_not_planar() {
    let mut room = crate::scene::builtin::room();
    let f = find_reflectors(&room).into_iter().find(|r| room.instances[r.instance].node == "builtin:floor").unwrap();
    let mesh = room.instances[f.instance].mesh;
    room.meshes[mesh].vertices[0].position[1] += 0.05;
    assert!(plane_of(&room, f.instance).is_none());
}

#[test]
fn a_declared_primitive_is_planar_however_bent_or_rough() {
    let mut room = crate::scene::builtin::room();
    let f = find_reflectors(&room).into_iter().find(|r| room.instances[r.instance].node == "builtin:floor").unwrap();
    let mesh = room.instances[f.instance].mesh;
    // Rippled by 5 cm and rough: not a reflector unless declared.
    room.meshes[mesh].vertices[0].position[1] += 0.05;
    let mat = room.meshes[mesh].material;
    room.materials[mat].roughness_factor = 0.9;
    assert!(!is_reflector(&room, f.instance));
    room.meshes[mesh].planar = true;
    assert!(is_reflector(&room, f.instance));
    let r = find_reflectors(&room).into_iter().find(|r| r.instance == f.instance).expect("declared reflector");
    assert!(r.plane.normal.dot(Vec3::Y) > 0.999, "{:?}", r.plane);
    // Declared but not reflecting at all: still none.
    room.materials[mat].reflection = Some(0.0);
    assert!(!is_reflector(&room, f.instance));
}
