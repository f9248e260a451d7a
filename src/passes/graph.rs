//! A frame as an ordered list of declared passes.
//!
//! Why: with more than one pass a frame, hand-placed barriers inside the
//! recorder drift from what the passes actually read and write, and every
//! new pass touches the recorder, the profiler and the bandwidth model. Here
//! each step declares the images it writes (as attachments of its
//! [`RenderPassDesc`], or as a mip-chain blit) and the images it samples;
//! [`FrameGraph::build`] derives, in one place, the layout each image is in
//! at every step and the barriers between steps, as plain data. The Vulkan
//! side turns those barriers into `vkCmdPipelineBarrier` in one function
//! (`vk::graph`), the forward renderer records the list, the profiler puts
//! a timestamp pair around each step (at render-pass boundaries only) and
//! the bandwidth model sums the same list. Models: kajiya's render graph
//! (passes declare reads and writes; the graph places the barriers) and
//! Granite's `RenderPassInfo` (load/store ops are data, audited).
//!
//! What the graph refuses at build time, so it is never a hazard at run
//! time: a step that reads an image no earlier step wrote (and that is not
//! imported, i.e. made at load, like a baked probe), an attachment index out
//! of range, and an attachment that a later step samples but whose render
//! pass does not declare it [`Consumer::Sampled`] (it would not be stored,
//! or not left in a readable layout).
//!
//! Render passes transition their own attachments (initial layout
//! UNDEFINED, since nothing is loaded; final layout the one the image's next
//! use needs), so between a render pass and a sampling step the barrier is
//! an execution and memory dependency only; a mip-chain step moves its
//! image from transfer layouts to shader-read itself and says so in its
//! declared entry and exit layouts.

use std::fmt;

use super::desc::{Consumer, RenderPassDesc};

/// An image's layout, in the renderer's terms.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    Undefined,
    ColorAttachment,
    DepthAttachment,
    /// Sampled in a fragment shader.
    ShaderRead,
    TransferSrc,
    TransferDst,
    Present,
}

/// How a step touches an image: what a barrier waits for or makes wait.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Use {
    /// Written as a colour attachment (colour-attachment output stage).
    ColorWrite,
    /// Written as a depth attachment (fragment-test stages).
    DepthWrite,
    /// Sampled by a fragment shader.
    Sampled,
    /// Blitted level to level (transfer stage, read and write).
    MipChain,
}

/// What a step does.
#[derive(Clone, Debug, PartialEq)]
pub enum StepKind {
    /// A render pass; `writes` name its attachments by index.
    Render(RenderPassDesc),
    /// A mip chain made by blits from level 0 of `image`: enters with level
    /// 0 in TRANSFER_SRC (the writing pass's final layout), leaves every
    /// level in SHADER_READ.
    MipChain { image: &'static str },
}

/// One image a step writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Write {
    pub image: &'static str,
    /// The attachment of the step's render pass (None for a blit step).
    pub attachment: Option<usize>,
}

/// One entry of the frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    pub name: &'static str,
    pub kind: StepKind,
    /// Images this step samples.
    pub reads: Vec<&'static str>,
    pub writes: Vec<Write>,
    /// The step's extent as a fraction of the frame's (1 for the main pass,
    /// `--dynamic-scale` for a reflection pass), for the bandwidth model.
    pub scale: f32,
}

impl Step {
    /// A render step writing every attachment in `images` (by position).
    pub fn render(desc: RenderPassDesc, images: &[(&'static str, usize)], reads: &[&'static str], scale: f32) -> Step {
        Step {
            name: desc.name,
            kind: StepKind::Render(desc),
            reads: reads.to_vec(),
            writes: images.iter().map(|&(image, a)| Write { image, attachment: Some(a) }).collect(),
            scale,
        }
    }

    /// A render step that writes each attachment of `desc` as the image of
    /// the attachment's name.
    pub fn from_desc(desc: RenderPassDesc, reads: &[&'static str], scale: f32) -> Step {
        let images: Vec<(&'static str, usize)> = desc.attachments.iter().enumerate().map(|(i, a)| (a.name, i)).collect();
        Step::render(desc, &images, reads, scale)
    }

    pub fn desc(&self) -> Option<&RenderPassDesc> {
        match &self.kind {
            StepKind::Render(d) => Some(d),
            StepKind::MipChain { .. } => None,
        }
    }
}

/// A dependency the recorder must place before a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Barrier {
    pub image: &'static str,
    /// The earlier use that must finish (and whose writes must be visible).
    pub from: Use,
    /// The use that waits.
    pub to: Use,
    pub old_layout: Layout,
    pub new_layout: Layout,
}

/// Why a frame description was refused.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum GraphError {
    #[error("pass {step:?} reads {image:?}, which no earlier pass writes")]
    ReadBeforeWrite { step: &'static str, image: &'static str },
    #[error("pass {step:?} writes {image:?} to attachment {attachment}, which its render pass does not have")]
    NoSuchAttachment { step: &'static str, image: &'static str, attachment: usize },
    #[error("pass {step:?} samples {image:?}, but {writer:?} does not declare that attachment as sampled (it would not be stored)")]
    NotSampled { step: &'static str, image: &'static str, writer: &'static str },
    #[error("two passes are named {0:?}")]
    DuplicateName(&'static str),
}

/// A validated frame: the steps in order and what was derived from them.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameGraph {
    pub steps: Vec<Step>,
    /// Per step, the barriers recorded just before it.
    pub before: Vec<Vec<Barrier>>,
    /// Per render step, per attachment: the final layout its render pass
    /// leaves the image in (the next use's, else the consumer's).
    pub final_layouts: Vec<Vec<Layout>>,
}

/// Where an image was last touched, while building.
#[derive(Clone, Copy)]
struct Last {
    step: usize,
    use_: Use,
    layout: Layout,
}

fn consumer_layout(c: Consumer, depth: bool) -> Layout {
    match c {
        Consumer::Readback => Layout::TransferSrc,
        Consumer::Present => Layout::Present,
        Consumer::Sampled => Layout::ShaderRead,
        Consumer::None if depth => Layout::DepthAttachment,
        Consumer::None => Layout::ColorAttachment,
    }
}

impl FrameGraph {
    /// Check `steps` and derive layouts and barriers. `imported` names the
    /// images made before the frame (baked at load), which any step may read.
    pub fn build(steps: Vec<Step>, imported: &[&'static str]) -> Result<FrameGraph, GraphError> {
        for (i, s) in steps.iter().enumerate() {
            if steps[..i].iter().any(|o| o.name == s.name) {
                return Err(GraphError::DuplicateName(s.name));
            }
        }
        let mut last: Vec<(&'static str, Last)> = Vec::new();
        let find = |last: &[(&'static str, Last)], img: &str| last.iter().rev().find(|(n, _)| *n == img).map(|(_, l)| *l);
        let mut before = vec![Vec::new(); steps.len()];
        for (i, s) in steps.iter().enumerate() {
            for &img in &s.reads {
                match find(&last, img) {
                    Some(l) => before[i].push(Self::handover(&steps, s.name, img, l, Use::Sampled, Layout::ShaderRead)?),
                    None if imported.contains(&img) => {}
                    None => return Err(GraphError::ReadBeforeWrite { step: s.name, image: img }),
                }
            }
            match &s.kind {
                StepKind::Render(d) => {
                    for w in &s.writes {
                        let a = w.attachment.filter(|&a| a < d.attachments.len()).ok_or(GraphError::NoSuchAttachment {
                            step: s.name,
                            image: w.image,
                            attachment: w.attachment.unwrap_or(usize::MAX),
                        })?;
                        let depth = d.attachments[a].format.is_depth();
                        let use_ = if depth { Use::DepthWrite } else { Use::ColorWrite };
                        // Write after read (the previous frame's or an earlier
                        // step's sampling) is ordered by the render pass's
                        // external dependency; only an earlier write in this
                        // frame needs a barrier here.
                        if let Some(l) = find(&last, w.image).filter(|l| l.use_ != Use::Sampled) {
                            before[i].push(Barrier {
                                image: w.image,
                                from: l.use_,
                                to: use_,
                                old_layout: l.layout,
                                new_layout: Layout::Undefined,
                            });
                        }
                        last.push((w.image, Last { step: i, use_, layout: consumer_layout(d.attachments[a].consumer, depth) }));
                    }
                }
                StepKind::MipChain { image } => {
                    let l = find(&last, image).ok_or(GraphError::ReadBeforeWrite { step: s.name, image })?;
                    before[i].push(Self::handover(&steps, s.name, image, l, Use::MipChain, Layout::TransferSrc)?);
                    last.push((image, Last { step: i, use_: Use::MipChain, layout: Layout::ShaderRead }));
                }
            }
        }
        let final_layouts = Self::final_layouts(&steps, &before);
        Ok(FrameGraph { steps, before, final_layouts })
    }

    /// The barrier from `l` (the image's last use) to `step`'s `to`. After a
    /// render pass the image is already in `layout` (its final layout is the
    /// next use's), and it must have been stored for a reader.
    fn handover(steps: &[Step], step: &'static str, image: &'static str, l: Last, to: Use, layout: Layout) -> Result<Barrier, GraphError> {
        let writer = &steps[l.step];
        let old_layout = match &writer.kind {
            StepKind::Render(d) => {
                let a = writer.writes.iter().find(|w| w.image == image).and_then(|w| w.attachment);
                if a.is_some_and(|a| d.attachments[a].consumer != Consumer::Sampled) {
                    return Err(GraphError::NotSampled { step, image, writer: writer.name });
                }
                layout
            }
            StepKind::MipChain { .. } => l.layout,
        };
        Ok(Barrier { image, from: l.use_, to, old_layout, new_layout: layout })
    }

    /// Each render attachment ends in the layout its next use asks for, else
    /// in its consumer's.
    fn final_layouts(steps: &[Step], before: &[Vec<Barrier>]) -> Vec<Vec<Layout>> {
        steps
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let Some(d) = s.desc() else { return Vec::new() };
                (0..d.attachments.len())
                    .map(|a| {
                        let own = consumer_layout(d.attachments[a].consumer, d.attachments[a].format.is_depth());
                        let Some(w) = s.writes.iter().find(|w| w.attachment == Some(a)) else { return own };
                        let next = before.iter().skip(i + 1).flatten().find(|b| b.image == w.image);
                        match next {
                            Some(b) if b.new_layout != Layout::Undefined => b.new_layout,
                            _ => own,
                        }
                    })
                    .collect()
            })
            .collect()
    }

    /// The render steps, in order.
    pub fn render_passes(&self) -> impl Iterator<Item = (&Step, &RenderPassDesc)> {
        self.steps.iter().filter_map(|s| s.desc().map(|d| (s, d)))
    }

    pub fn names(&self) -> Vec<&'static str> {
        self.steps.iter().map(|s| s.name).collect()
    }

    pub fn step(&self, name: &str) -> Option<&Step> {
        self.steps.iter().find(|s| s.name == name)
    }
}

impl fmt::Display for FrameGraph {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (s, b) in self.steps.iter().zip(&self.before) {
            let writes: Vec<&str> = s.writes.iter().map(|w| w.image).collect();
            write!(f, "{} (writes {:?}, reads {:?}, {} barrier(s)); ", s.name, writes, s.reads, b.len())?;
        }
        Ok(())
    }
}

#[cfg(test)]
#[path = "graph_tests.rs"]
mod tests;
