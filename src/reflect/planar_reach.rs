//! Where a frame's planar reflection can show: the screen rectangle that the
//! dynamic objects' mirror images cover, grown by what the reflector's reads
//! can reach. The planar pass renders only there, and the reflector's draw
//! samples the planar image only there.
//!
//! Why: the planar image holds the dynamic objects alone, with coverage in
//! alpha, and everywhere else it is alpha 0, where the reflector's
//! `mix(static, dynamic, 0)` is the static reflection exactly. The room's
//! torus mirrors into about 2% of the frame, yet the whole floor paid a
//! bilinear RGBA16F fetch for it, and the pass cleared and stored a whole
//! 640×360 image. So the pass's render area and scissor are
//! [`PlanarReach::image`], and the reflector is drawn twice over: with the
//! planar lookup inside [`PlanarReach::frame`], and with the variant that has
//! none in the bands around it ([`PixelRect::minus`]). The two variants run
//! the same operations up to that `mix`, so the picture is the same.
//!
//! Why the margins are what they are ([`read_margin`]): a reflector pixel
//! reads level k bilinearly, which touches level-k texels up to one level-k
//! texel away, about 2^(k+1) level-0 texels at the chain's rounded sizes;
//! and each blit of the chain spreads level 0 by 2^k more. With `made`
//! levels the deepest read level is `made - 1`, so 2^(made+1) + 2 level-0
//! texels bound both: outside the frame rectangle grown by that, every texel
//! a read touches is one the objects never reached; inside it, every texel a
//! read touches lies in the image rectangle, which the pass cleared and drew
//! this frame. What lies outside the image rectangle is last frame's, and no
//! read reaches it.
//!
//! The footprint is the dynamic boxes' corners projected by the planar
//! pass's own view-projection (its x, y and w rows are the main camera's
//! after the mirror; the oblique near plane changes only z). A corner at or
//! behind the eye gives the whole frame: no saving, and never a cut.

use glam::{Mat4, Vec4};

use crate::scene::Aabb;

/// A rectangle of pixels (or texels), `[x0, x1) × [y0, y1)`, y down.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct PixelRect {
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
}

impl PixelRect {
    pub fn full(width: u32, height: u32) -> PixelRect {
        PixelRect { x0: 0, y0: 0, x1: width, y1: height }
    }
    pub fn is_empty(&self) -> bool {
        self.x0 >= self.x1 || self.y0 >= self.y1
    }
    pub fn width(&self) -> u32 {
        self.x1.saturating_sub(self.x0)
    }
    pub fn height(&self) -> u32 {
        self.y1.saturating_sub(self.y0)
    }
    pub fn area(&self) -> u64 {
        u64::from(self.width()) * u64::from(self.height())
    }
    pub fn contains(&self, x: u32, y: u32) -> bool {
        x >= self.x0 && x < self.x1 && y >= self.y0 && y < self.y1
    }
    /// The pixels in both (empty when they do not overlap).
    pub fn intersect(self, o: PixelRect) -> PixelRect {
        PixelRect { x0: self.x0.max(o.x0), y0: self.y0.max(o.y0), x1: self.x1.min(o.x1), y1: self.y1.min(o.y1) }
    }
    /// Grown by `m` on every side, clamped to `[0, width) × [0, height)`.
    pub fn grow(self, m: u32, width: u32, height: u32) -> PixelRect {
        PixelRect {
            x0: self.x0.saturating_sub(m),
            y0: self.y0.saturating_sub(m),
            x1: self.x1.saturating_add(m).min(width),
            y1: self.y1.saturating_add(m).min(height),
        }
    }
    /// The same region in an image of `to` texels standing for a frame of
    /// `from` pixels (the planar image at `--dynamic-scale`), rounded outward.
    pub fn rescaled(self, from: (u32, u32), to: (u32, u32)) -> PixelRect {
        let down = |v: u32, f: u32, t: u32| ((u64::from(v) * u64::from(t)) / u64::from(f.max(1))) as u32;
        let up = |v: u32, f: u32, t: u32| (u64::from(v) * u64::from(t)).div_ceil(u64::from(f.max(1))) as u32;
        PixelRect {
            x0: down(self.x0, from.0, to.0),
            y0: down(self.y0, from.1, to.1),
            x1: up(self.x1, from.0, to.0).min(to.0),
            y1: up(self.y1, from.1, to.1).min(to.1),
        }
    }
    /// Disjoint rectangles that cover `self` less `inner` (at most four: the
    /// bands above and below `inner`, then left and right of it); `self`
    /// alone when they do not overlap.
    pub fn minus(self, inner: PixelRect) -> Vec<PixelRect> {
        let i = self.intersect(inner);
        if i.is_empty() {
            return if self.is_empty() { Vec::new() } else { vec![self] };
        }
        [
            PixelRect { y1: i.y0, ..self },
            PixelRect { y0: i.y1, ..self },
            PixelRect { x1: i.x0, y0: i.y0, y1: i.y1, ..self },
            PixelRect { x0: i.x1, y0: i.y0, y1: i.y1, ..self },
        ]
        .into_iter()
        .filter(|r| !r.is_empty())
        .collect()
    }
}

/// Level-0 texels by which a read can stray from the texel it is centred
/// on, with `made` levels of the chain made (see the module docs).
pub fn read_margin(made: u32) -> u32 {
    (2u32 << made.clamp(1, 24)) + 2
}

/// One frame's planar reach: the reflector's pixels that read the planar
/// image (`frame`, its scissor) and the image's texels the pass renders
/// (`image`, its render area and scissor).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PlanarReach {
    pub frame: PixelRect,
    pub image: PixelRect,
}

impl PlanarReach {
    /// The whole frame and image (a box reaching behind the eye).
    pub fn full(frame: (u32, u32), image: (u32, u32)) -> PlanarReach {
        PlanarReach { frame: PixelRect::full(frame.0, frame.1), image: PixelRect::full(image.0, image.1) }
    }
}

/// The pixels of a `frame`-sized target that `boxes` can cover under
/// `view_proj` (clip y up, as naga's output flips it; Vulkan's 0..w depth),
/// rounded outward: None when no box has a corner in front of the eye or
/// all project outside the frame, the whole frame when a corner lies at or
/// behind the eye plane.
pub fn footprint(view_proj: Mat4, boxes: &[Aabb], frame: (u32, u32)) -> Option<PixelRect> {
    let (w, h) = (frame.0 as f32, frame.1 as f32);
    let (mut lo, mut hi) = (glam::Vec2::splat(f32::INFINITY), glam::Vec2::splat(f32::NEG_INFINITY));
    for b in boxes.iter().filter(|b| !b.is_empty()) {
        for c in b.corners() {
            let clip: Vec4 = view_proj * c.extend(1.0);
            let px = glam::Vec2::new((clip.x / clip.w + 1.0) * 0.5 * w, (1.0 - clip.y / clip.w) * 0.5 * h);
            if clip.w <= 0.0 || !px.is_finite() {
                return Some(PixelRect::full(frame.0, frame.1));
            }
            lo = lo.min(px);
            hi = hi.max(px);
        }
    }
    if !lo.is_finite() || !hi.is_finite() {
        return None;
    }
    // One pixel outward for the rounding of a vertex onto the pixel grid.
    let clamp = |v: f32, top: f32| v.clamp(0.0, top) as u32;
    let r = PixelRect {
        x0: clamp(lo.x.floor() - 1.0, w),
        y0: clamp(lo.y.floor() - 1.0, h),
        x1: clamp(hi.x.ceil() + 1.0, w),
        y1: clamp(hi.y.ceil() + 1.0, h),
    };
    (!r.is_empty()).then_some(r)
}

/// The planar reach of one frame: `boxes` (the dynamic objects' bounds at
/// this frame's time, in the frame uniforms' space) under the planar pass's
/// `view_proj`, for a `frame`-sized target and an `image`-sized planar
/// image whose chain makes `made` levels. None: nothing to reflect.
pub fn reach(view_proj: Mat4, boxes: &[Aabb], frame: (u32, u32), image: (u32, u32), made: u32) -> Option<PlanarReach> {
    let seen = footprint(view_proj, boxes, frame)?;
    let m = read_margin(made);
    // The margin is in image texels; in frame pixels it is that many times
    // the frame's pixels per texel, rounded up.
    let per_texel = frame.0.div_ceil(image.0.max(1)).max(frame.1.div_ceil(image.1.max(1))).max(1);
    let frame_rect = seen.grow(m * per_texel, frame.0, frame.1);
    let image_rect = frame_rect.rescaled(frame, image).grow(m, image.0, image.1);
    Some(PlanarReach { frame: frame_rect, image: image_rect })
}

#[cfg(test)]
#[path = "planar_reach_tests.rs"]
mod tests;
