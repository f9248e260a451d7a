//! What the forward renderer holds and chose, read from its own objects
//! (the profile's features, the tests of pruning): accessors only.

use super::{ForwardRenderer, ResourceCounts};
use crate::passes::forward::{ForwardConfig, draw_list};
use crate::passes::graph::FrameGraph;
use crate::scene::Scene;
use crate::vk::bake::BakedProbe;
use crate::vk::error::GpuError;
use crate::vk::frame::FRAMES_IN_FLIGHT;

impl ForwardRenderer<'_> {
    /// The static frame's passes, in recording order (the profile's rows).
    pub fn graph(&self) -> &FrameGraph {
        &self.graph
    }

    /// The fullest frame with dynamic passes, when the scene needs them.
    pub fn dynamic_graph(&self) -> Option<&FrameGraph> {
        self.dynamic_graphs.iter().rev().flatten().next()
    }

    /// The passes the last recorded frame ran, in order.
    pub fn last_frame_passes(&self) -> Vec<&'static str> {
        let s = ((self.frame + FRAMES_IN_FLIGHT as u64 - 1) % FRAMES_IN_FLIGHT as u64) as usize;
        self.slot_graph(s).names()
    }

    /// The graph slot `s` recorded.
    pub(super) fn slot_graph(&self, s: usize) -> &FrameGraph {
        let planar = self.planar_reach.get(s).is_some_and(|r| r.is_some());
        let cube = self.cube_faces.get(s).is_some_and(|f| f.1 > 0);
        match usize::from(planar) | usize::from(cube) << 1 {
            0 => &self.graph,
            i => self.dynamic_graphs[i - 1].as_ref().unwrap_or(&self.graph),
        }
    }

    /// Where the last recorded frame's planar reflection could show (None:
    /// it recorded no planar pass).
    pub fn last_planar_reach(&self) -> Option<crate::reflect::planar_reach::PlanarReach> {
        let s = ((self.frame + FRAMES_IN_FLIGHT as u64 - 1) % FRAMES_IN_FLIGHT as u64) as usize;
        self.planar_reach[s]
    }

    /// The share of the planar image the frames rendered so far cleared,
    /// drew and stored, on average (frames without the pass count 0); None
    /// without a planar pass. What the bandwidth model scales the pass by.
    pub fn planar_share(&self) -> Option<f64> {
        let p = self.planar.as_ref()?;
        let (texels, frames) = self.planar_texels;
        let full = u64::from(p.target.extent.width) * u64::from(p.target.extent.height);
        Some(if frames == 0 || full == 0 { 1.0 } else { texels as f64 / (frames * full) as f64 })
    }

    /// The planar pass's image size (None: no planar pass).
    pub fn planar_extent(&self) -> Option<(u32, u32)> {
        self.planar.as_ref().map(|p| (p.target.extent.width, p.target.extent.height))
    }

    /// The dynamic images' mip chains (see `passes::dynamic::levels_read`).
    pub fn dynamic_chains(&self) -> crate::passes::dynamic::DynamicChains {
        crate::passes::dynamic::DynamicChains {
            planar: self.planar.as_ref().map(|p| (p.target.read, p.target.levels)),
            cube: self.cube.as_ref().map(|c| (c.read, c.levels)),
        }
    }

    /// The faces (first, count) the last recorded frame drew into the
    /// dynamic cube; (0, 0) without a cube pass.
    pub fn last_cube_faces(&self) -> (u32, u32) {
        let s = ((self.frame + FRAMES_IN_FLIGHT as u64 - 1) % FRAMES_IN_FLIGHT as u64) as usize;
        self.cube_faces[s]
    }

    pub fn config(&self) -> &ForwardConfig {
        &self.config
    }

    /// Objects waiting in the deletion queue.
    pub fn pending_deletions(&self) -> usize {
        self.garbage.len()
    }

    /// The baked probe, when reflections are on.
    pub fn probe(&self) -> Option<&BakedProbe> {
        self.probe.as_ref().and_then(|p| p.baked.first())
    }

    /// Device memory the allocator holds: (allocated, reserved) bytes.
    pub fn memory_report(&self) -> (u64, u64) {
        self.alloc.as_ref().map_or((0, 0), |a| {
            let r = a.generate_report();
            (r.total_allocated_bytes, r.total_capacity_bytes)
        })
    }

    /// What the renderer holds, counted from its objects.
    pub fn resource_counts(&self) -> ResourceCounts {
        let probe_sets = self.probe.as_ref().map_or(0, |p| p.binding().sets.len());
        ResourceCounts {
            probe_cubes: self.probe_count(),
            probe_sets,
            mesh_set_layouts: self.mesh_set_layouts,
            mesh_pipelines: self.pipelines.len(),
            descriptor_sets: self.frame_sets.len()
                + 1
                + probe_sets
                + self.planar.as_ref().map_or(0, |p| p.frame_sets.len() + 1)
                + self.cube.as_ref().map_or(0, |c| c.set_count()),
            dynamic_images: 2 * (usize::from(self.planar.is_some()) + usize::from(self.cube.is_some())),
            dynamic_pipelines: self.planar.as_ref().map_or(0, |p| p.pipelines.len()) + self.cube.as_ref().map_or(0, |c| c.pipelines.len()),
            cube_images: if self.cube.is_some() { 2 } else { 0 },
        }
    }

    /// How many mesh pipelines the pass made (one per distinct `PipelineKey`).
    pub fn pipeline_count(&self) -> usize {
        self.pipelines.len()
    }

    /// The shader modules the mesh pipelines use, by name (`mesh_opaque_local2_tm`,
    /// ...): what tests assert to know which variant ran.
    pub fn mesh_modules(&self) -> std::collections::BTreeSet<&'static str> {
        self.pipelines
            .keys()
            .filter_map(|k| crate::shaders::mesh_module(&crate::passes::forward::shader_key(k, &self.mesh_variant)).map(|m| m.name))
            .collect()
    }

    /// Whether the mesh fragment shaders read their constants from flat
    /// varyings (`passes::keys::ShaderKey::flat_constants`).
    pub fn flat_constants(&self) -> bool {
        self.mesh_variant.flat_constants
    }

    /// Who does the sRGB conversions (`crate::srgb`): the scene textures held
    /// as linear A2B10G10R10, and whether the mesh shader encodes the output.
    pub fn srgb_in_shader(&self) -> (usize, bool) {
        (self.scene.as_ref().map_or(0, |s| s.linear10_textures), self.config().shader_encodes_output())
    }

    /// Bake passes each probe went through (1 + bounces; 0 without probes).
    pub fn bake_passes(&self) -> u32 {
        self.probe.as_ref().map_or(0, |p| p.bounces_baked)
    }

    /// How many of `scene`'s draws take the contained variant at time `t`.
    pub fn contained_count(&self, scene: &Scene, t: f32) -> usize {
        let Some(p) = self.probe.as_ref() else { return 0 };
        draw_list(scene, t, &|i, m| p.contained(scene, i, m)).iter().filter(|d| d.key.contained).count()
    }

    /// How many probes were baked (0 with reflections off).
    pub fn probe_count(&self) -> usize {
        self.probe.as_ref().map_or(0, |p| p.baked.len())
    }

    /// Every face of every mip of the baked probe (None with reflections off).
    pub fn read_probe(&mut self) -> Result<Option<crate::passes::bake::CubeData>, GpuError> {
        let (Some(p), Some(alloc)) = (self.probe.as_ref(), self.alloc.as_mut()) else { return Ok(None) };
        match p.baked.first() {
            Some(b) => crate::vk::cube_io::read_cube(self.ctx, alloc, b).map(Some),
            None => Ok(None),
        }
    }
}
