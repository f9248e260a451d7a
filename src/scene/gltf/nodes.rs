//! The node hierarchy: world matrices, instances, the camera, lights and
//! reflection probes (node extras, parsed by `crate::reflect::probe`).
//!
//! Why the graph is checked before it is walked: glTF requires the nodes to
//! form a forest, but a file can say otherwise (a cycle, a node with two
//! parents, a scene listing a child node as a root). Walking such a graph
//! naively recurses forever or draws things twice. [`validate::node_parents`]
//! proves it is a forest first, and the walk itself is an explicit stack
//! with a visited set, so it is bounded by the node count whatever the file
//! says. Meshes are converted when a node first uses them, so a broken mesh
//! that no node draws does not stop the scene (it is reported as unused).
//!
//! Why dynamic marking happens here: whether a node moves depends on its
//! ancestors, and the walk is the one place that sees the path from a root.
//! A node is dynamic when an animation targets it or an ancestor (it gets
//! the [`Chain`] from the topmost animated ancestor down), or when it or an
//! ancestor carries `extras.refllab.dynamic: true` (a child moves with its
//! parent). A skinned node stays static and at rest: skins are not played.

use std::collections::HashMap;
use std::collections::hash_map::Entry;
use std::sync::Arc;

use glam::{DMat4, DVec3, Mat4, Quat, Vec3};
use gltf::json;
use json::validation::Checked;

use super::animation::Animated;
use super::material::Materials;
use super::mesh;
use super::source::Source;
use crate::scene::animation::{Chain, Link};
use crate::scene::{Camera, Instance, Light, LightKind, Mesh, Motion, Projection, SceneError, SceneWarning, validate};

#[derive(Default)]
pub struct Walk {
    pub meshes: Vec<Mesh>,
    pub instances: Vec<Instance>,
    pub camera: Option<Camera>,
    pub lights: Vec<Light>,
    /// Reflection probes declared in node extras (`extras.refllab.probe`).
    pub probes: Vec<crate::reflect::Probe>,
    /// Every position above is relative to this ([`anchor`]).
    pub anchor: DVec3,
}

/// The nodes to draw: the default scene, else scene 0, else every root node.
fn roots(src: &Source, parents: &[Option<usize>]) -> Result<Vec<usize>, SceneError> {
    let root = &src.root;
    let scene = match root.scene {
        Some(s) => {
            Some((s.value(), root.scenes.get(s.value()).ok_or_else(|| src.err("/scene", format!("scene {} does not exist", s.value())))?))
        }
        None => root.scenes.first().map(|s| (0, s)),
    };
    let Some((si, scene)) = scene else {
        return Ok(parents.iter().enumerate().filter(|(_, p)| p.is_none()).map(|(n, _)| n).collect());
    };
    let mut out = Vec::with_capacity(scene.nodes.len());
    for (k, n) in scene.nodes.iter().enumerate() {
        let ptr = format!("/scenes/{si}/nodes/{k}");
        match parents.get(n.value()) {
            None => return Err(src.err(ptr, format!("node {} does not exist", n.value()))),
            Some(Some(p)) => return Err(src.err(ptr, format!("node {} is not a root node (its parent is node {p})", n.value()))),
            Some(None) => out.push(n.value()),
        }
    }
    Ok(out)
}

/// A node's local transform (glTF §3.5.2: matrix, else T * R * S).
fn local(src: &Source, n: usize, node: &json::Node) -> Result<Mat4, SceneError> {
    let ptr = format!("/nodes/{n}");
    if let Some(m) = node.matrix {
        if m.iter().any(|c| !c.is_finite()) {
            return Err(src.err(format!("{ptr}/matrix"), "matrix is not finite"));
        }
        return Ok(Mat4::from_cols_array(&m));
    }
    let t = node.translation.unwrap_or([0.0; 3]);
    let s = node.scale.unwrap_or([1.0; 3]);
    if t.iter().any(|c| !c.is_finite()) {
        return Err(src.err(format!("{ptr}/translation"), "translation is not finite"));
    }
    if s.iter().any(|c| !c.is_finite()) {
        return Err(src.err(format!("{ptr}/scale"), "scale is not finite"));
    }
    let r = validate::unit_quaternion(node.rotation.as_ref().map_or([0.0, 0.0, 0.0, 1.0], |q| q.0))
        .map_err(|p| src.err(format!("{ptr}/rotation"), p))?;
    Ok(Mat4::from_scale_rotation_translation(Vec3::from(s), Quat::from_array(r), Vec3::from(t)))
}

/// The scene's anchor (`Scene::anchor_for`): the centre of the f64 world
/// positions of the nodes that draw a mesh, else of every node. A node's
/// position, not its mesh's bounds: meshes are not converted yet, and any
/// point within the scene keeps f32 exact over its extent. (Vertices are
/// f32 in the file, so a mesh whose own vertices lie far out was snapped
/// before it was loaded.) Problems are left to [`walk`] to report.
fn anchor(src: &Source, roots: &[usize], children: &[Vec<usize>]) -> DVec3 {
    let mut stack: Vec<(usize, DMat4)> = roots.iter().map(|&n| (n, DMat4::IDENTITY)).collect();
    let (mut meshes, mut all) = (Vec::new(), Vec::new());
    let mut seen = vec![false; children.len()];
    while let Some((n, above)) = stack.pop() {
        let (Some(node), Some(seen)) = (src.root.nodes.get(n), seen.get_mut(n)) else { continue };
        if std::mem::replace(seen, true) {
            continue;
        }
        let Ok(local) = local(src, n, node) else { continue };
        let world = above * local.as_dmat4();
        let p = world.w_axis.truncate();
        if p.is_finite() {
            if node.mesh.is_some() {
                meshes.push(p);
            }
            all.push(p);
        }
        stack.extend(children.get(n).into_iter().flatten().map(|&c| (c, world)));
    }
    crate::scene::Scene::anchor_for(if meshes.is_empty() { all } else { meshes })
}

/// `b`, relative to `anchor`, back in world space for the coordinate checks.
fn absolute(b: crate::scene::Aabb, anchor: DVec3) -> ([f32; 3], [f32; 3]) {
    ((b.min.as_dvec3() + anchor).as_vec3().to_array(), (b.max.as_dvec3() + anchor).as_vec3().to_array())
}

/// What a node passes down to its children.
#[derive(Clone)]
struct Above {
    /// Relative to the anchor, composed in f64.
    world: DMat4,
    /// The animated chain ending at this node, if it or an ancestor is animated.
    chain: Option<Chain>,
    /// It or an ancestor is marked `extras.refllab.dynamic`.
    declared: bool,
}

pub fn walk(src: &mut Source, mats: &mut Materials, anims: &Animated, warnings: &mut Vec<SceneWarning>) -> Result<Walk, SceneError> {
    let children: Vec<Vec<usize>> = src.root.nodes.iter().map(|n| n.children.iter().flatten().map(|c| c.value()).collect()).collect();
    let parents = validate::node_parents(&children).map_err(|e| src.err(format!("/nodes/{}", e.node), e.problem))?;
    let roots = roots(src, &parents)?;
    let anchor = anchor(src, &roots, &children);
    let top = Above { world: DMat4::from_translation(-anchor), chain: None, declared: false };
    let mut stack: Vec<(usize, Above)> = roots.into_iter().rev().map(|n| (n, top.clone())).collect();
    let mut visited = vec![false; parents.len()];
    let mut converted: HashMap<usize, Vec<usize>> = HashMap::new();
    let mut out = Walk { anchor, ..Walk::default() };
    let (mut warned_skin, mut warned_morph) = (false, false);
    while let Some((n, above)) = stack.pop() {
        let ptr = format!("/nodes/{n}");
        match visited.get_mut(n) {
            Some(v) if !*v => *v = true,
            Some(_) => return Err(src.err(ptr, "node is reached twice (listed more than once in the scene)")),
            None => return Err(src.err(ptr, "node does not exist")),
        }
        let Some(node) = src.root.nodes.get(n).cloned() else {
            return Err(src.err(ptr, "node does not exist"));
        };
        let local = local(src, n, &node)?;
        let world64 = above.world * local.as_dmat4();
        let world = world64.as_mat4();
        if !world.is_finite() {
            return Err(src.err(ptr, "world transform is not finite"));
        }
        let link = anims.get(&n).map_or(Link::Fixed(local), |t| Link::Animated(Arc::clone(t)));
        let chain = match (&above.chain, &link) {
            (Some(c), _) => Some(c.then(link)),
            (None, Link::Animated(_)) => Some(Chain { base: above.world.as_mat4(), links: vec![link] }),
            (None, Link::Fixed(_)) => None,
        };
        let here = Above { world: world64, declared: above.declared || declared_dynamic(src, n, &node, warnings), chain };
        if let Some(m) = node.mesh.map(|m| m.value()) {
            if node.skin.is_some() && !warned_skin {
                warned_skin = true;
                let why = "skinning is not supported; skinned meshes are drawn at rest, in their bind pose";
                super::warn(warnings, &src.file, &format!("{ptr}/skin"), why);
            }
            let morphs =
                src.root.meshes.get(m).is_some_and(|j| j.primitives.iter().any(|p| p.targets.as_ref().is_some_and(|t| !t.is_empty())));
            if morphs && !warned_morph {
                warned_morph = true;
                let why = format!("mesh {m} has morph targets, which are not supported; it is drawn in its base shape");
                super::warn(warnings, &src.file, &ptr, why);
            }
            if let Entry::Vacant(slot) = converted.entry(m) {
                slot.insert(convert_mesh(src, mats, m, &mut out.meshes, warnings)?);
            }
            let motion = match (&here.chain, here.declared) {
                _ if node.skin.is_some() => None,
                (Some(c), _) => Some(Motion::Animated(Arc::new(c.clone()))),
                (None, true) => Some(Motion::Declared),
                (None, false) => None,
            };
            for &mesh in converted.get(&m).into_iter().flatten() {
                let bounds = out.meshes.get(mesh).map(|x| x.bounds).filter(|b| !b.is_empty());
                if let Some((min, max)) = bounds.map(|b| absolute(b.transformed(world), anchor)) {
                    validate::world_bounds(min, max).map_err(|p| src.err(&ptr, format!("mesh {m} as placed by this node: {p}")))?;
                }
                if let (Some(b), Some(Motion::Animated(chain))) = (bounds, &motion) {
                    animated_bounds(chain, b).map_err(|p| src.err(&ptr, format!("mesh {m} as animated: {p}")))?;
                }
                out.instances.push(Instance {
                    mesh,
                    world,
                    mirrored: world.determinant() < 0.0,
                    motion: motion.clone(),
                    node: ptr.clone(),
                });
            }
        }
        if let Some(extras) = node.extras.as_deref() {
            if let Some(probe) = crate::reflect::probe_from_extras(extras.get(), &ptr, &src.file, world, anchor, warnings)? {
                out.probes.push(probe);
            }
        }
        if let (None, Some(c)) = (&out.camera, node.camera) {
            out.camera = Some(camera(src, c.value(), n, world, anchor)?);
        }
        if let Some(l) = node.extensions.as_ref().and_then(|e| e.khr_lights_punctual.as_ref()) {
            if let Some(light) = light(src, l.light.value(), n, world, warnings)? {
                out.lights.push(light);
            }
        }
        for &c in children.get(n).into_iter().flatten().rev() {
            stack.push((c, here.clone()));
        }
    }
    for m in 0..src.root.meshes.len() {
        if !converted.contains_key(&m) {
            super::warn(warnings, &src.file, &format!("/meshes/{m}"), "mesh is not used by the scene");
        }
    }
    Ok(out)
}

/// The world bounds of `bounds` moved by `chain` at every key time of its
/// tracks, checked like a node's rest bounds (LINEAR and STEP translations
/// reach their extremes at keys; a spline's overshoot between keys is not
/// covered).
fn animated_bounds(chain: &Chain, bounds: crate::scene::Aabb) -> Result<(), String> {
    let mut times: Vec<f32> = Vec::new();
    for link in &chain.links {
        if let Link::Animated(t) = link {
            times.extend(t.translation.iter().flat_map(|k| &k.times));
            times.extend(t.rotation.iter().flat_map(|k| &k.times));
            times.extend(t.scale.iter().flat_map(|k| &k.times));
        }
    }
    times.sort_by(f32::total_cmp);
    times.dedup();
    for t in times {
        let b = bounds.transformed(chain.world_at(t));
        validate::world_bounds(b.min.to_array(), b.max.to_array()).map_err(|p| format!("at t = {t} s: {p}"))?;
    }
    Ok(())
}

/// Whether node `n` carries `extras.refllab.dynamic: true`; any other
/// value there is warned about and read as false.
fn declared_dynamic(src: &Source, n: usize, node: &json::Node, warnings: &mut Vec<SceneWarning>) -> bool {
    let Some(extras) = node.extras.as_deref() else { return false };
    let value: Option<serde_json::Value> = serde_json::from_str(extras.get()).ok();
    match value.as_ref().and_then(|v| v.get("refllab")).and_then(|r| r.get("dynamic")) {
        None => false,
        Some(serde_json::Value::Bool(b)) => *b,
        Some(other) => {
            let why = format!("extras.refllab.dynamic must be true or false, found {other}; the node is static");
            super::warn(warnings, &src.file, &format!("/nodes/{n}/extras/refllab/dynamic"), why);
            false
        }
    }
}

/// Every drawable primitive of glTF mesh `m`, as indices into `meshes`.
fn convert_mesh(
    src: &mut Source,
    mats: &mut Materials,
    m: usize,
    meshes: &mut Vec<Mesh>,
    warnings: &mut Vec<SceneWarning>,
) -> Result<Vec<usize>, SceneError> {
    let Some(json_mesh) = src.root.meshes.get(m) else {
        return Err(src.err(format!("/meshes/{m}"), "mesh does not exist"));
    };
    let materials: Vec<Option<usize>> = json_mesh.primitives.iter().map(|p| p.material.map(|i| i.value())).collect();
    let mut list = Vec::new();
    for (p, material) in materials.into_iter().enumerate() {
        if let Some(mut mesh) = mesh::convert(src, m, p, 0, warnings)? {
            mesh.material = mats.index(src, material, warnings)?;
            meshes.push(mesh);
            list.push(meshes.len() - 1);
        }
    }
    Ok(list)
}

/// The camera of node `n`: view is the inverse of its world matrix with the
/// rotation orthonormalised (cameras under scaled parents are common, and a
/// scaled or mirrored view matrix would distort the projection).
fn camera(src: &Source, c: usize, n: usize, world: Mat4, anchor: DVec3) -> Result<Camera, SceneError> {
    let ptr = format!("/cameras/{c}");
    let Some(cam) = src.root.cameras.get(c) else {
        return Err(src.err(format!("/nodes/{n}/camera"), format!("camera {c} does not exist")));
    };
    use json::camera::Type;
    let projection = match cam.type_ {
        Checked::Valid(Type::Perspective) => {
            let p = cam.perspective.as_ref().ok_or_else(|| src.err(&ptr, "type is perspective but perspective is missing"))?;
            validate::perspective(p.yfov, p.aspect_ratio, p.znear, p.zfar).map_err(|e| src.err(&ptr, e))?;
            Projection::Perspective { yfov: p.yfov, aspect: p.aspect_ratio, znear: p.znear, zfar: p.zfar }
        }
        Checked::Valid(Type::Orthographic) => {
            let o = cam.orthographic.as_ref().ok_or_else(|| src.err(&ptr, "type is orthographic but orthographic is missing"))?;
            validate::orthographic(o.xmag, o.ymag, o.znear, o.zfar).map_err(|e| src.err(&ptr, e))?;
            Projection::Orthographic { xmag: o.xmag, ymag: o.ymag, znear: o.znear, zfar: o.zfar }
        }
        Checked::Invalid => return Err(src.err(format!("{ptr}/type"), "unknown camera type")),
    };
    let z = world.z_axis.truncate().normalize_or_zero();
    let x = world.y_axis.truncate().cross(z).normalize_or_zero();
    if z == Vec3::ZERO || x == Vec3::ZERO {
        return Err(src.err(format!("/nodes/{n}"), "camera node's transform is degenerate (zero scale)"));
    }
    let eye = (world.w_axis.truncate().as_dvec3() + anchor).as_vec3().to_array();
    validate::world_bounds(eye, eye).map_err(|p| src.err(format!("/nodes/{n}"), format!("camera position: {p}")))?;
    let y = z.cross(x);
    let rigid = Mat4::from_cols(x.extend(0.0), y.extend(0.0), z.extend(0.0), world.w_axis.truncate().extend(1.0));
    let camera = Camera { name: cam.name.clone().unwrap_or_else(|| ptr.clone()), view: rigid.inverse(), projection };
    // Parameters can be in range and still overflow the matrix (a yfov of
    // 1e-45 is positive): check it at the extreme aspects the CLI allows.
    for aspect in [1.0 / 16384.0, 16384.0] {
        validate::projection(&camera.proj_matrix(aspect).to_cols_array()).map_err(|p| src.err(&ptr, p))?;
    }
    Ok(camera)
}

/// KHR_lights_punctual light `l` placed by node `n`. Invalid lights are
/// skipped with a warning (the renderer adds a default light if none is left).
fn light(src: &Source, l: usize, n: usize, world: Mat4, warnings: &mut Vec<SceneWarning>) -> Result<Option<Light>, SceneError> {
    use json::extensions::scene::khr_lights_punctual::Type;
    let ptr = format!("/extensions/KHR_lights_punctual/lights/{l}");
    let lights = src.root.extensions.as_ref().and_then(|e| e.khr_lights_punctual.as_ref()).map_or(&[][..], |k| &k.lights[..]);
    let Some(json) = lights.get(l) else {
        return Err(src.err(format!("/nodes/{n}/extensions/KHR_lights_punctual/light"), format!("light {l} does not exist")));
    };
    let range = json.range.filter(|r| r.is_finite() && *r > 0.0);
    let point = LightKind::Point { position: world.w_axis.truncate(), range };
    let direction = world.transform_vector3(Vec3::NEG_Z).normalize_or_zero();
    let kind = if json.color.iter().any(|c| !c.is_finite() || *c < 0.0) || !json.intensity.is_finite() || json.intensity < 0.0 {
        Err(format!("colour {:?} or intensity {} is negative or not finite", json.color, json.intensity))
    } else {
        match json.type_ {
            Checked::Valid(Type::Directional) if direction == Vec3::ZERO => Err("directional light's node has zero scale".to_string()),
            Checked::Valid(Type::Directional) => Ok(LightKind::Directional { direction }),
            Checked::Valid(Type::Point) => Ok(point),
            Checked::Valid(Type::Spot) => {
                super::warn(warnings, &src.file, &ptr, "spot lights are drawn as point lights");
                Ok(point)
            }
            Checked::Invalid => Err("unknown light type".to_string()),
        }
    };
    let kind = match kind {
        Ok(k) => k,
        Err(why) => {
            super::warn(warnings, &src.file, &ptr, format!("{why}; light ignored"));
            return Ok(None);
        }
    };
    Ok(Some(Light { kind, color: Vec3::from(json.color), intensity: json.intensity }))
}
