//! The forward pass's draws: which pipeline variant each instance takes
//! (`PipelineKey`) and the order they are submitted in. The order is the
//! lever that matters on a CPU rasterizer and a fill-bound phone alike: the
//! depth test can only reject a hidden fragment before shading it if what
//! hides it was drawn first, so opaque draws go front to back, with
//! geometry that encloses the view (a room's floor, walls and ceiling) keyed
//! by its farthest corner so it comes after the props standing in it
//! (measured in the README's "The draw order, measured"). On a tiler with
//! hidden-surface removal the order is neutral: same draws, same pass.

use glam::Mat4;

use super::mesh_key::{has_vertex_colors, texture_bits};
use crate::reflect::planar_reach::PixelRect;
use crate::scene::{Aabb, AlphaMode, Scene};

/// Fixed-function state that selects a pipeline variant.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct PipelineKey {
    pub alpha: AlphaKey,
    pub double_sided: bool,
    /// The instance's transform mirrors, so its front face is clockwise.
    pub mirrored: bool,
    /// The draw lies in its probe's box, out of every other probe's reach:
    /// the shader variant without
    /// the box projection's fallbacks or the influence fade
    /// (`reflect::box_projection::contained_applies`).
    pub contained: bool,
    /// The material's textures, as `keys::ShaderKey::textures` bits.
    pub textures: u8,
    /// The mesh has vertex colours that are not all white.
    pub vertex_colors: bool,
    /// The draw is the planar reflector whose dynamic pass ran this frame
    /// (set per frame by the renderer; `keys::ShaderKey::planar`).
    pub planar: bool,
    /// The draw samples the dynamic cube, whose pass ran this frame
    /// (set per frame by the renderer; `keys::ShaderKey::dyn_cube`).
    pub dyn_cube: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum AlphaKey {
    Opaque,
    Mask,
    Blend,
}

impl From<AlphaMode> for AlphaKey {
    fn from(a: AlphaMode) -> Self {
        match a {
            AlphaMode::Opaque => AlphaKey::Opaque,
            AlphaMode::Mask => AlphaKey::Mask,
            AlphaMode::Blend => AlphaKey::Blend,
        }
    }
}

/// One draw of the forward pass.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Draw {
    pub instance: usize,
    pub mesh: usize,
    pub material: usize,
    pub key: PipelineKey,
    pub model: Mat4,
    /// The pixels this draw may cover (its scissor); None: the pass's whole
    /// area. Set by [`split_at`] for the planar reflector.
    pub scissor: Option<PixelRect>,
}

/// `draw` as drawn in a `full`-sized pass when only `inner` may need its
/// `inside` key (the planar reflector's lookup, within the planar reach):
/// that key scissored to `inner`, then its own key in the bands around it
/// (`PixelRect::minus`), which tile the rest. The pieces cover each pixel
/// once, so the depth test and the picture are the draw's; an `inner` that
/// is the whole pass gives the one draw with `inside`.
pub fn split_at(draw: Draw, inside: PipelineKey, inner: PixelRect, full: PixelRect) -> Vec<Draw> {
    if inner == full {
        return vec![Draw { key: inside, ..draw }];
    }
    let inner = inner.intersect(full);
    let mut out = Vec::with_capacity(5);
    if !inner.is_empty() {
        out.push(Draw { key: inside, scissor: Some(inner), ..draw });
    }
    out.extend(full.minus(inner).into_iter().map(|r| Draw { scissor: Some(r), ..draw }));
    out
}

/// The draws of one frame at time `t`, in submission order: opaque and
/// masked draws front to back by view depth ([`sort_depth`]: the bounds'
/// centre, or their farthest corner for geometry enclosing the view), so
/// the depth test rejects hidden fragments before they are shaded (the
/// cost that matters on lavapipe and on a fill-bound phone; pipeline
/// changes are cheap next to a fragment shader run per hidden pixel), then
/// blended draws back to front, as alpha blending needs. Equal depths fall
/// back to pipeline, material and instance index, so the order is the
/// same every run. `contained` says whether instance `i` drawn with
/// `model` takes the contained variant.
pub fn draw_list(scene: &Scene, t: f32, contained: &dyn Fn(usize, &Mat4) -> bool) -> Vec<Draw> {
    let view = scene.camera.view;
    let camera = scene.camera.position();
    let mut draws: Vec<(Draw, f32)> = scene
        .instances
        .iter()
        .enumerate()
        .map(|(i, inst)| {
            let mesh = &scene.meshes[inst.mesh];
            let mat = &scene.materials[mesh.material];
            let model = inst.world_at(t);
            let world = mesh.bounds.transformed(model);
            // Blended draws keep the centre: back to front is for their blending, not for the depth test.
            let depth = if mat.alpha_mode == AlphaMode::Blend {
                -view.transform_point3(world.center()).z
            } else {
                sort_depth(&view, camera, &world)
            };
            let key = PipelineKey {
                alpha: mat.alpha_mode.into(),
                double_sided: mat.double_sided,
                mirrored: model.determinant() < 0.0,
                contained: contained(i, &model),
                textures: texture_bits(mat),
                vertex_colors: has_vertex_colors(mesh),
                planar: false,
                dyn_cube: false,
            };
            (Draw { instance: i, mesh: inst.mesh, material: mesh.material, key, model, scissor: None }, depth)
        })
        .filter(|(d, _)| !scene.meshes[d.mesh].indices.is_empty())
        .collect();
    draws.sort_by(|(a, da), (b, db)| {
        let blend_a = a.key.alpha == AlphaKey::Blend;
        let blend_b = b.key.alpha == AlphaKey::Blend;
        let ties = || a.key.cmp(&b.key).then(a.material.cmp(&b.material)).then(a.instance.cmp(&b.instance));
        blend_a.cmp(&blend_b).then_with(|| if blend_a { db.total_cmp(da) } else { da.total_cmp(db) }).then_with(ties)
    });
    draws.into_iter().map(|(d, _)| d).collect()
}

/// The view depth an opaque draw sorts by, from its world-space bounds.
/// Geometry that encloses the view (bounds that contain the camera on at
/// least two axes: a floor or ceiling under or over it, a wall spanning its
/// width and height) sorts by its farthest corner, anything else by its
/// centre. By centre alone a room's floor and walls (centres mid-room) come
/// before the props standing near the far wall, which then shade over
/// already shaded floor and wall; measured with the occlusion query
/// (fragments past the depth test per pixel, 1280×720), the built-in room
/// goes from 1.156 to 1.009 and the peer room from 1.020 to 1.000. Sorting
/// everything by its farthest corner does as well on rooms but worse on the
/// Khronos models (BoxAnimated 0.472 → 0.497, OrientationTest 0.226 →
/// 0.240), whose draws enclose nothing and keep the centre here.
fn sort_depth(view: &Mat4, camera: glam::Vec3, world: &Aabb) -> f32 {
    let inside = camera.cmpge(world.min) & camera.cmple(world.max);
    if inside.bitmask().count_ones() < 2 {
        return -view.transform_point3(world.center()).z;
    }
    world.corners().map(|p| -view.transform_point3(p).z).fold(f32::NEG_INFINITY, f32::max)
}

/// Drops the draws whose bounds lie wholly outside the frame's view: all
/// eight corners of the world bounds outside one plane of `view_proj`
/// ([`Aabb::may_be_in_view`], the planar pass's test too), with the bounds taken relative
/// to `origin` as the frame's matrix is (`Camera::view_proj_relative`). The
/// clipper would discard their triangles anyway; this saves their vertices,
/// clipping and binning, which a tiler pays for in bandwidth. Per frame,
/// after [`draw_list`]: pipelines are made at load for every draw, culled or
/// not, because the camera moves. Conservative (a box that straddles a plane
/// is kept), so the picture cannot change. A frame with nothing in view
/// keeps its draws, which the clipper then discards: an empty pass would
/// leave its output touched by no pipeline, which Arm's redundant-attachment
/// check flags (the reason setup keeps two subpasses for a scene with no
/// draws at all).
/// In place and allocation-free, testing each draw once: the draws in view
/// are moved to the front in order, so when none is, nothing has moved.
pub fn cull_to_view(scene: &Scene, draws: &mut Vec<Draw>, view_proj: Mat4, origin: glam::Vec3) {
    let mut kept = 0;
    for i in 0..draws.len() {
        let b = scene.meshes[draws[i].mesh].bounds.transformed(draws[i].model);
        if (Aabb { min: b.min - origin, max: b.max - origin }).may_be_in_view(view_proj) {
            draws.swap(kept, i);
            kept += 1;
        }
    }
    if kept > 0 {
        draws.truncate(kept);
    }
}

/// Undo `draw_list`'s depth sort for opaque and masked draws: scene
/// (instance) order, blended draws still last and back to front. Only for
/// measuring and testing what the sort buys; the picture must not change.
pub fn scene_order(draws: &mut [Draw]) {
    // Stable: the blended draws keep their back-to-front order.
    draws.sort_by_key(|d| if d.key.alpha == AlphaKey::Blend { (1, 0) } else { (0, d.instance) });
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) fn two_box_scene(second: glam::Mat4, alpha: AlphaMode) -> Scene {
        let mut s = crate::scene::builtin::room();
        let mesh = s.instances[0].mesh;
        s.instances.truncate(0);
        s.materials.push(crate::scene::Material { alpha_mode: alpha, ..Default::default() });
        s.meshes[mesh].material = s.materials.len() - 1;
        for (i, world) in [glam::Mat4::from_translation(glam::Vec3::new(0.0, 1.0, -1.0)), second].into_iter().enumerate() {
            s.instances.push(crate::scene::Instance {
                mesh,
                world,
                mirrored: world.determinant() < 0.0,
                motion: None,
                node: format!("n{i}"),
            });
        }
        s
    }

    #[test]
    fn a_mirroring_transform_selects_the_clockwise_variant() {
        let s = two_box_scene(glam::Mat4::from_scale(glam::Vec3::new(-1.0, 1.0, 1.0)), AlphaMode::Opaque);
        let d = draw_list(&s, 0.0, &|_, _| false);
        assert_eq!(d.iter().filter(|d| d.key.mirrored).count(), 1);
        assert_eq!(d.iter().filter(|d| !d.key.mirrored).count(), 1);
    }

    #[test]
    fn blended_draws_come_last_and_back_to_front() {
        // Camera of the room looks down -Z from z ≈ 4.8: z = -5 is farther than z = -1.
        let mut s = two_box_scene(glam::Mat4::from_translation(glam::Vec3::new(0.0, 1.0, -5.0)), AlphaMode::Blend);
        let room = crate::scene::builtin::room();
        let blend_mesh = s.instances[0].mesh;
        let extra = room
            .instances
            .iter()
            .find(|i| i.mesh != blend_mesh && room.materials[room.meshes[i.mesh].material].alpha_mode == AlphaMode::Opaque);
        s.instances.push(extra.expect("an opaque room instance").clone());
        let d = draw_list(&s, 0.0, &|_, _| false);
        assert_eq!(d.last().map(|d| d.key.alpha), Some(AlphaKey::Blend));
        let blended: Vec<_> = d.iter().filter(|d| d.key.alpha == AlphaKey::Blend).collect();
        assert_eq!(blended.len(), 2);
        assert_eq!(s.instances[blended[0].instance].node, "n1", "the farther box is drawn first");
        assert_ne!(d[0].key.alpha, AlphaKey::Blend);
    }

    #[test]
    fn opaque_draws_go_front_to_back_and_the_order_is_deterministic() {
        let room = crate::scene::builtin::room();
        let view = room.camera.view;
        let depth = |d: &Draw| sort_depth(&view, room.camera.position(), &room.meshes[d.mesh].bounds.transformed(d.model));
        let a = draw_list(&room, 0.0, &|_, _| false);
        let opaque: Vec<f32> = a.iter().filter(|d| d.key.alpha != AlphaKey::Blend).map(depth).collect();
        assert!(opaque.len() > 3, "{}", opaque.len());
        assert!(opaque.windows(2).all(|w| w[0] <= w[1]), "{opaque:?}");
        // Shuffled instances give the same order of (node) draws.
        let mut shuffled = room.clone();
        shuffled.instances.reverse();
        let b = draw_list(&shuffled, 0.0, &|_, _| false);
        let nodes = |s: &Scene, l: &[Draw]| l.iter().map(|d| s.instances[d.instance].node.clone()).collect::<Vec<_>>();
        let (na, nb) = (nodes(&room, &a), nodes(&shuffled, &b));
        // Ties are broken by instance index, which the shuffle reversed: compare depths then.
        assert_eq!(a.iter().map(depth).collect::<Vec<_>>(), b.iter().map(depth).collect::<Vec<_>>());
        assert_eq!(na.len(), nb.len());
        assert_eq!(a, draw_list(&room, 0.0, &|_, _| false));
    }

    #[test]
    fn the_room_shell_is_drawn_after_the_props_it_encloses() {
        let room = crate::scene::builtin::room();
        let d = draw_list(&room, 0.0, &|_, _| false);
        let node = |d: &Draw| room.instances[d.instance].node.trim_start_matches("builtin:");
        let at = |pred: &dyn Fn(&str) -> bool| d.iter().enumerate().filter(|(_, d)| pred(node(d))).map(|(i, _)| i).collect::<Vec<_>>();
        // The shell in view (the back wall is behind the camera).
        let shell = at(&|n| ["floor", "ceiling", "wall_far", "wall_left", "wall_right"].contains(&n));
        let props = at(&|n| ["pillar_", "crate", "cabinet", "bench", "pedestal", "chrome_sphere"].iter().any(|p| n.starts_with(p)));
        assert_eq!(shell.len(), 5, "{:?}", d.iter().map(node).collect::<Vec<_>>());
        assert!(props.len() >= 8, "{props:?}");
        let order = d.iter().map(node).collect::<Vec<_>>();
        assert!(shell.iter().min() > props.iter().max(), "shell at {shell:?}, props at {props:?}: {order:?}");
        // By bounds centre alone (the old key) the floor came before the far pillars.
        let view = room.camera.view;
        let centre = |n: &str| {
            let i = room.instances.iter().find(|i| i.node.trim_start_matches("builtin:") == n).expect(n);
            -view.transform_point3(room.meshes[i.mesh].bounds.transformed(i.world_at(0.0)).center()).z
        };
        assert!(centre("floor") < centre("pillar_0"), "the control: the floor's centre is nearer than a far pillar's");
    }

    #[test]
    fn culling_drops_only_what_lies_wholly_outside_the_view() {
        let room = crate::scene::builtin::room();
        let mut d = draw_list(&room, 0.0, &|_, _| false);
        let before: Vec<String> = d.iter().map(|d| room.instances[d.instance].node.clone()).collect();
        let view_proj = room.camera.view_proj(16.0 / 9.0);
        cull_to_view(&room, &mut d, view_proj, glam::Vec3::ZERO);
        let after: Vec<String> = d.iter().map(|d| room.instances[d.instance].node.clone()).collect();
        // Behind the camera (the eye at z = 4.8 looking down -Z): the back wall
        // (z = 6) and its window. Beside and above the 60° view: the left
        // window at z = 2.8 (70° to the left, the half width is 46° at 16:9)
        // and the ceiling light at z = 2 (34° up, the top edge is 21° up).
        let mut dropped: Vec<&str> = before.iter().filter(|n| !after.contains(n)).map(|n| n.as_str()).collect();
        dropped.sort_unstable();
        assert_eq!(
            dropped,
            ["builtin:ceiling_light_1", "builtin:wall_back", "builtin:window_back", "builtin:window_left_1"],
            "dropped {dropped:?}"
        );
        // What is kept keeps its order; the floor, which passes under the camera, is kept.
        assert!(before.iter().filter(|n| after.contains(n)).eq(after.iter()));
        assert!(after.contains(&"builtin:floor".to_string()));
        // The same result with the bounds and the matrix both relative to an origin.
        let origin = glam::Vec3::new(3.0, -2.0, 7.0);
        let mut rel = draw_list(&room, 0.0, &|_, _| false);
        cull_to_view(&room, &mut rel, room.camera.view_proj_relative(16.0 / 9.0, origin), origin);
        assert_eq!(rel, d);
        // Facing away from everything: nothing in view keeps every draw.
        let away = room.camera.proj_matrix(16.0 / 9.0)
            * Mat4::look_at_rh(glam::Vec3::new(0.0, 1.6, 50.0), glam::Vec3::new(0.0, 1.6, 60.0), glam::Vec3::Y);
        let mut all = draw_list(&room, 0.0, &|_, _| false);
        cull_to_view(&room, &mut all, away, glam::Vec3::ZERO);
        assert_eq!(all.len(), before.len());
    }

    #[test]
    fn enclosing_bounds_sort_by_their_farthest_corner_others_by_their_centre() {
        // Camera at the origin looking down -Z.
        let view = Mat4::IDENTITY;
        let floor = Aabb { min: glam::Vec3::new(-5.0, -1.6, -10.0), max: glam::Vec3::new(5.0, -1.6, 2.0) };
        assert_eq!(sort_depth(&view, glam::Vec3::ZERO, &floor), 10.0);
        let prop = Aabb { min: glam::Vec3::new(-0.5, -1.6, -9.0), max: glam::Vec3::new(0.5, -0.6, -8.0) };
        assert_eq!(sort_depth(&view, glam::Vec3::ZERO, &prop), 8.5);
        // Inside on one axis only (a pillar beside the camera): still its centre.
        let pillar = Aabb { min: glam::Vec3::new(2.0, -1.6, -3.0), max: glam::Vec3::new(2.5, 2.4, -2.5) };
        assert_eq!(sort_depth(&view, glam::Vec3::ZERO, &pillar), 2.75);
    }

    #[test]
    fn a_split_draw_takes_its_inside_key_in_the_inner_rectangle_and_its_own_around_it() {
        let s = crate::scene::builtin::room();
        let d = draw_list(&s, 0.0, &|_, _| false)[0];
        let inside = PipelineKey { planar: true, ..d.key };
        let full = PixelRect::full(64, 48);
        // The whole pass: one draw with the inside key, unscissored.
        assert_eq!(split_at(d, inside, full, full), vec![Draw { key: inside, ..d }]);
        let inner = PixelRect { x0: 10, y0: 20, x1: 30, y1: 25 };
        let parts = split_at(d, inside, inner, full);
        assert_eq!(parts[0], Draw { key: inside, scissor: Some(inner), ..d });
        assert!(parts[1..].iter().all(|p| p.key == d.key && p.instance == d.instance && p.model == d.model));
        // Every pixel once: the inside key exactly in `inner`.
        for y in 0..48 {
            for x in 0..64 {
                let hits: Vec<&Draw> = parts.iter().filter(|p| p.scissor.is_some_and(|r| r.contains(x, y))).collect();
                assert_eq!(hits.len(), 1, "({x}, {y})");
                let in_inner = (10..30).contains(&x) && (20..25).contains(&y);
                assert_eq!(hits[0].key.planar, in_inner, "({x}, {y})");
            }
        }
        // An empty inner rectangle: the draw's own key everywhere.
        assert_eq!(split_at(d, inside, PixelRect::default(), full), vec![Draw { scissor: Some(full), ..d }]);
    }
}
