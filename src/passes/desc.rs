//! Render passes as data.
//!
//! Why data first: on a tiler, what a pass costs in bandwidth is decided by
//! its attachments' load and store ops, not by its draws. Describing passes
//! as plain values before any Vulkan object exists lets one description feed
//! the Vulkan render pass, the tile audit ([`RenderPassDesc::audit`]), the
//! debug names and (later) the bandwidth model, so they cannot disagree.
//!
//! The rules the audit enforces (Arm's tile rules, Granite's discipline):
//! - every attachment starts with CLEAR or DONT_CARE; LOAD must be a
//!   deliberate act ([`LoadOp::Load`] exists but no current pass uses it);
//! - only attachments that something consumes afterwards ([`Consumer`]) are
//!   stored; everything else is DONT_CARE and TRANSIENT, so on Mali it lives
//!   in tile memory and never reaches DRAM;
//! - MSAA resolves inside the pass (a resolve attachment), never with
//!   vkCmdResolveImage.

use std::collections::BTreeSet;
use std::fmt;
use std::sync::Mutex;

static AUDITED: Mutex<BTreeSet<&'static str>> = Mutex::new(BTreeSet::new());

/// The names of every render pass audited at creation in this process: what
/// a test checks to know the audit covers every pass the binary builds.
pub fn audited_passes() -> BTreeSet<&'static str> {
    AUDITED.lock().map(|s| s.clone()).unwrap_or_default()
}

/// Attachment formats the renderer uses, in its own terms.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Format {
    Rgba8Srgb,
    Bgra8Srgb,
    Bgra8Unorm,
    /// A UNORM swapchain (the tone map encodes sRGB itself).
    Rgba8Unorm,
    Rgba16Float,
    Rgba32Float,
    /// Packed unsigned float (B10G11R11): 32 bits of HDR, half of RGBA16F's
    /// tile footprint. No alpha, no negative values.
    B10G11R11Float,
    Depth32Float,
    Depth24S8,
    Depth16,
}

impl Format {
    pub fn bytes_per_pixel(self) -> u32 {
        match self {
            Format::Rgba8Srgb
            | Format::Bgra8Srgb
            | Format::Bgra8Unorm
            | Format::Rgba8Unorm
            | Format::B10G11R11Float
            | Format::Depth32Float
            | Format::Depth24S8 => 4,
            Format::Rgba16Float => 8,
            Format::Rgba32Float => 16,
            Format::Depth16 => 2,
        }
    }
    pub fn is_depth(self) -> bool {
        matches!(self, Format::Depth32Float | Format::Depth24S8 | Format::Depth16)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LoadOp {
    Clear,
    DontCare,
    /// Reads the previous contents from memory: costs a full read on a tiler.
    Load,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StoreOp {
    Store,
    DontCare,
}

/// Who reads an attachment after its render pass ends. `None` means nobody:
/// the attachment must then be transient and not stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Consumer {
    None,
    /// Read by a transfer: copied to the host (headless output, `--hdr-out`,
    /// NaN checks).
    Readback,
    /// Presented to a swapchain.
    Present,
    /// Sampled by a later pass.
    Sampled,
}

#[derive(Clone, Debug, PartialEq)]
pub struct AttachmentDesc {
    pub name: &'static str,
    pub format: Format,
    pub samples: u32,
    pub load: LoadOp,
    pub store: StoreOp,
    /// TRANSIENT_ATTACHMENT usage, and LAZILY_ALLOCATED memory if the device has it.
    pub transient: bool,
    pub consumer: Consumer,
}

#[derive(Clone, Debug, PartialEq)]
pub struct SubpassDesc {
    pub name: &'static str,
    /// Indices into [`RenderPassDesc::attachments`].
    pub colors: Vec<usize>,
    /// Parallel to `colors`: where each colour resolves, if multisampled.
    pub resolves: Vec<Option<usize>>,
    pub inputs: Vec<usize>,
    pub depth: Option<usize>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct RenderPassDesc {
    pub name: &'static str,
    pub attachments: Vec<AttachmentDesc>,
    pub subpasses: Vec<SubpassDesc>,
    /// Multiview: every subpass renders this many views (array layers) at
    /// once; 1 is an ordinary pass. Bandwidth scales with it.
    pub views: u32,
}

/// A broken tile rule, as the audit reports it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AuditViolation {
    pub pass: &'static str,
    pub attachment: &'static str,
    pub rule: &'static str,
}

impl fmt::Display for AuditViolation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}: {}", self.pass, self.attachment, self.rule)
    }
}

impl RenderPassDesc {
    /// Check the tile rules in the module docs. Empty means compliant.
    pub fn audit(&self) -> Vec<AuditViolation> {
        let mut v = Vec::new();
        let mut bad = |a: &AttachmentDesc, rule| v.push(AuditViolation { pass: self.name, attachment: a.name, rule });
        for a in &self.attachments {
            if a.load == LoadOp::Load {
                bad(a, "LOAD_OP_LOAD reads old contents from memory; clear or don't care instead");
            }
            match (a.consumer, a.store) {
                (Consumer::None, StoreOp::Store) => bad(a, "stored but nothing consumes it"),
                (Consumer::None, StoreOp::DontCare) if !a.transient => bad(a, "never leaves the pass but is not TRANSIENT"),
                (Consumer::Readback | Consumer::Present | Consumer::Sampled, StoreOp::DontCare) => {
                    bad(a, "consumed after the pass but not stored")
                }
                _ => {}
            }
            if a.transient && a.store == StoreOp::Store {
                bad(a, "TRANSIENT but stored");
            }
        }
        for s in &self.subpasses {
            for (c, r) in s.colors.iter().zip(&s.resolves) {
                if let Some(r) = r {
                    if self.attachments[*c].samples == 1 || self.attachments[*r].samples != 1 {
                        bad(&self.attachments[*r], "resolve must go from a multisampled to a single-sample attachment");
                    }
                }
            }
        }
        v
    }

    /// [`Self::audit`], and note the pass's name in [`audited_passes`]: the
    /// Vulkan side calls this for every render pass it creates.
    pub fn audit_at_creation(&self) -> Vec<AuditViolation> {
        if let Ok(mut names) = AUDITED.lock() {
            names.insert(self.name);
        }
        self.audit()
    }

    /// Bits of colour (and input) attachment per pixel in each subpass: Arm
    /// merges subpasses on tile up to 128 bits per pixel.
    pub fn color_bits_per_pixel(&self, subpass: usize) -> u32 {
        let s = &self.subpasses[subpass];
        s.colors.iter().map(|&c| self.attachments[c].format.bytes_per_pixel() * 8 * self.attachments[c].samples).sum()
    }
}
