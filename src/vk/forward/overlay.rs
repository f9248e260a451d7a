//! The probe-box overlay's switch (see `vk::wireframe`): made on, retired
//! through the deletion queue off, so a renderer without it holds nothing for it.

use super::{ForwardRenderer, Garbage};
use crate::passes::desc::Format;
use crate::scene::Scene;
use crate::vk::error::GpuError;
use crate::vk::wireframe::{Wireframe, WireframeTarget};

impl ForwardRenderer<'_> {
    /// Show or hide the probe boxes as lines over the output. Off retires the
    /// overlay's pipeline through the deletion queue (no wait); on makes it.
    pub fn set_probe_boxes(&mut self, scene: &Scene, on: bool) -> Result<(), GpuError> {
        match (on, self.wireframe.take()) {
            (true, None) => {
                let probes = crate::reflect::probe::resolve_probes(&scene.probes, scene.static_bounds());
                let boxes = probes.iter().map(|p| (p.bounds.min - self.origin, p.bounds.max - self.origin)).collect();
                // The last subpass: the tone-map one, or the only one of a
                // one-subpass frame (MSAA samples and depth there).
                let last =
                    self.desc.subpasses.len().checked_sub(1).ok_or_else(|| GpuError::Unsupported("a pass with no subpass".into()))?;
                let colour = self.desc.subpasses[last].colors.first().map(|&c| &self.desc.attachments[c]);
                let target = WireframeTarget {
                    render_pass: self.render_pass,
                    subpass: last as u32,
                    samples: colour.map_or(1, |a| a.samples),
                    encode: matches!(self.config.output_format, Format::Bgra8Unorm | Format::Rgba8Unorm),
                };
                self.wireframe = Some(Wireframe::new(self.ctx, target, boxes)?);
            }
            (false, Some(w)) => self.garbage.defer(self.frame.saturating_sub(1), Garbage::Wireframe(w)),
            (_, w) => self.wireframe = w,
        }
        Ok(())
    }

    /// Whether the probe-box overlay exists (it has no objects while off).
    pub fn probe_boxes(&self) -> bool {
        self.wireframe.is_some()
    }
}
