//! Which roughness each level of a probe's GGX chain holds.
//!
//! Why not always `lod = roughness × (mips − 1)` ([`roughness_to_lod`]): a
//! material's roughness then falls between two levels, and every lookup is
//! trilinear, two levels fetched and blended. A Mali texture unit takes two
//! cycles for a trilinear fetch and one for a bilinear one, and llvmpipe
//! fetches the second level only when some lane's LOD has a fraction
//! (rounding the probe LOD took 12% off the built-in room's frame with every
//! feature on, lavapipe, 2026-12-22). Where every draw that samples a probe
//! takes its roughness from the material factor (no metallic-roughness
//! texture), the roughness values are known at load: the bake can prefilter
//! a level at exactly a material's roughness, and that material's lookup is
//! then one level, bilinear, and closer to its lobe than a blend of two.
//!
//! The rule, written once here: start from the linear schedule; each distinct
//! roughness, heaviest first (by the surface that uses it), claims its
//! nearest level when that level is unclaimed and less than half a step
//! away. So every level stays within half a step of its linear roughness,
//! the schedule stays strictly increasing, and a roughness that claims
//! nothing blends the two levels around it, linearly in roughness, as
//! before. Level 0 is the capture itself, and it already holds every
//! roughness whose lobe is narrower than one of its texels ([`sharp_limit`]:
//! 0.049 at 256², whose texel spans 0.35°): a prefilter at such a roughness
//! would return the capture, so those materials read level 0 alone (the
//! built-in room's polished floor, 0.04, and a roughness-0 mirror), and a
//! roughness between that limit and level 1 blends from the limit. A probe that some draw samples with
//! a metallic-roughness texture keeps the linear schedule, because that
//! draw's LOD is computed per pixel by the shader's `roughness_to_lod`.
//!
//! [`roughness_to_lod`]: super::roughness_to_lod

use crate::scene::Scene;

/// The roughness of each level of a prefiltered chain, strictly increasing
/// from 0 at level 0.
#[derive(Clone, Debug, PartialEq)]
pub struct LodSchedule {
    levels: Vec<f32>,
    /// Roughness at or below this reads level 0 alone (0 for the linear schedule).
    sharp: f32,
}

/// The roughness whose reflected GGX lobe is one texel of a `size`² face
/// wide at half maximum: for small α = roughness², D(h) halves where
/// tan²θh = α²(√2 − 1), so the reflected lobe (θr = 2θh) is about 2.57α
/// wide; a face texel spans about (π/2) / size. A prefilter at any lower
/// roughness returns the capture up to texel error.
pub fn sharp_limit(size: u32) -> f32 {
    let texel = std::f32::consts::FRAC_PI_2 / size.max(1) as f32;
    (texel / (4.0 * (2f32.sqrt() - 1.0).sqrt())).sqrt()
}

impl LodSchedule {
    /// Level `i` holds roughness `i / (mips − 1)`: [`super::lod_to_roughness`].
    pub fn linear(mips: u32) -> Self {
        let mips = mips.max(1);
        Self { levels: (0..mips).map(|m| super::lod_to_roughness(m as f32, mips)).collect(), sharp: 0.0 }
    }

    /// The linear schedule of a `size`² chain of `mips` levels with levels
    /// claimed by `uses`: (roughness, weight) pairs, in any order, repeats
    /// summed (see the module docs for the rule).
    pub fn claimed(size: u32, mips: u32, uses: &[(f32, f32)]) -> Self {
        let mut s = Self::linear(mips);
        let last = s.levels.len() - 1;
        if last == 0 {
            return s;
        }
        // Kept below level 1's roughness (only a face of a few texels comes
        // near it), so the LOD stays increasing.
        s.sharp = sharp_limit(size).min(0.75 * s.levels[1]);
        let mut distinct: Vec<(f32, f32)> = Vec::new();
        for &(r, w) in uses.iter().filter(|(r, w)| r.is_finite() && w.is_finite()) {
            let r = r.clamp(0.0, 1.0);
            match distinct.iter_mut().find(|(d, _)| d.to_bits() == r.to_bits()) {
                Some(d) => d.1 += w.max(0.0),
                None => distinct.push((r, w.max(0.0))),
            }
        }
        // Heaviest first; equal weights by roughness, so the result does not
        // depend on the order of `uses`.
        distinct.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.total_cmp(&b.0)));
        let mut claimed = vec![false; last + 1];
        for (r, _) in distinct {
            let x = r * last as f32;
            let i = x.round() as usize;
            // Level 0 (the capture) and the last level (roughness 1) are
            // never moved: 0 and 1 already land on them.
            if (1..last).contains(&i) && (x - i as f32).abs() < 0.5 && r > s.sharp && !claimed[i] {
                s.levels[i] = r;
                claimed[i] = true;
            }
        }
        s
    }

    /// The claimed schedule for probe `probe` of `scene`, given each
    /// instance's (primary, secondary) probe pair: from the materials of the
    /// instances that sample it, weighted by the surface of their world
    /// bounds; linear when one of them has a metallic-roughness texture.
    pub fn for_probe(scene: &Scene, pairs: &[(usize, usize)], probe: usize, size: u32, mips: u32) -> Self {
        let mut uses = Vec::new();
        for (inst, _) in scene.instances.iter().zip(pairs).filter(|(_, p)| p.0 == probe || p.1 == probe) {
            let mesh = &scene.meshes[inst.mesh];
            let Some(m) = scene.materials.get(mesh.material) else { continue };
            if m.metallic_roughness_texture.is_some() {
                return Self::linear(mips);
            }
            let e = mesh.bounds.transformed(inst.world).extent();
            uses.push((m.roughness_factor, 2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)));
        }
        Self::claimed(size, mips, &uses)
    }

    /// The levels' roughness, level 0 first.
    pub fn levels(&self) -> &[f32] {
        &self.levels
    }

    /// The roughness level `level` holds (the last level's beyond the chain).
    pub fn roughness(&self, level: u32) -> f32 {
        self.levels[(level as usize).min(self.levels.len() - 1)]
    }

    /// The roughness at or below which a lookup reads level 0 alone.
    pub fn sharp(&self) -> f32 {
        self.sharp
    }

    /// The LOD that gives `roughness` (clamped to [0, 1]): 0 up to
    /// [`Self::sharp`], exactly `i` where level `i` holds it, else linear
    /// between the two levels around it (from the sharp limit below level 1).
    pub fn lod(&self, roughness: f32) -> f32 {
        let r = roughness.clamp(0.0, 1.0);
        let l = &self.levels;
        if r <= self.sharp {
            return 0.0;
        }
        match l.iter().position(|&x| x >= r) {
            None => (l.len() - 1) as f32,
            Some(0) => 0.0,
            Some(i) if l[i] == r => i as f32,
            Some(1) => (r - self.sharp) / (l[1] - self.sharp),
            Some(i) => (i - 1) as f32 + (r - l[i - 1]) / (l[i] - l[i - 1]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reflect::roughness_to_lod;

    #[test]
    fn the_linear_schedule_is_roughness_to_lod() {
        for mips in [1, 2, 7, 9] {
            let s = LodSchedule::linear(mips);
            assert_eq!(s.levels().len(), mips as usize);
            for k in 0..=40 {
                let r = k as f32 / 40.0;
                assert!((s.lod(r) - roughness_to_lod(r, mips)).abs() < 1e-5, "{mips} mips, roughness {r}");
            }
        }
    }

    #[test]
    fn a_claimed_roughness_is_a_whole_level_and_the_schedule_stays_increasing() {
        // The built-in room's roughness values, heavier surfaces first.
        let uses = [
            (0.9, 60.0),
            (0.85, 40.0),
            (0.6, 50.0),
            (0.04, 100.0),
            (0.4, 2.0),
            (0.5, 3.0),
            (0.8, 8.0),
            (0.7, 1.0),
            (0.45, 4.0),
            (0.3, 5.0),
            (0.05, 1.0),
        ];
        let s = LodSchedule::claimed(256, 9, &uses);
        let l = s.levels();
        assert!(l.windows(2).all(|w| w[0] < w[1]), "strictly increasing: {l:?}");
        assert_eq!((l[0], l[8]), (0.0, 1.0), "the capture and roughness 1 stay");
        for (i, &r) in l.iter().enumerate() {
            assert!((r * 8.0 - i as f32).abs() < 0.5, "level {i} holds {r}: within half a step");
        }
        // 0.9 (7.2) outweighs 0.85 (6.8) for level 7, 0.8 (6.4) 0.7 (5.6)
        // for 6, 0.45 (3.6) 0.5 (4.0) for 4; the floor's 0.04 (0.32) is
        // nearest level 0, which no claim moves.
        for (r, lod) in [(0.9, 7.0), (0.8, 6.0), (0.6, 5.0), (0.45, 4.0), (0.4, 3.0), (0.3, 2.0)] {
            assert_eq!(s.lod(r), lod, "roughness {r}");
        }
        // Under one texel of the 256² capture: level 0 alone.
        assert!((0.048..0.05).contains(&s.sharp()), "{}", s.sharp());
        assert_eq!(s.lod(0.04), 0.0, "the floor's lobe is narrower than a texel");
        // Unclaimed: between the levels around them, never a whole level.
        for r in [0.85f32, 0.7, 0.5, 0.05] {
            let lod = s.lod(r);
            assert!(lod.fract() > 0.0 && (lod - r * 8.0).abs() < 1.0, "roughness {r}: lod {lod}");
        }
        assert_eq!(s.lod(0.0), 0.0);
        assert_eq!(s.lod(1.0), 8.0);
    }

    #[test]
    fn the_sharp_limit_is_a_texel_wide_lobe() {
        // 2.57 α = (π/2) / 256 at α = 0.0487².
        assert!((sharp_limit(256) - 0.0487).abs() < 5e-4, "{}", sharp_limit(256));
        assert!((sharp_limit(64) / sharp_limit(256) - 2.0).abs() < 1e-4, "roughness goes as the square root of the texel");
        let s = LodSchedule::claimed(64, 7, &[]);
        assert_eq!((s.lod(sharp_limit(64)), s.lod(0.0)), (0.0, 0.0));
        let above = s.lod(sharp_limit(64) + 0.01);
        assert!(above > 0.0 && above < 0.2, "{above}: continuous above the limit");
        assert_eq!(s.lod(1.0 / 6.0), 1.0, "level 1 still holds its roughness");
        assert_eq!(LodSchedule::claimed(1 << 20, 21, &[]).sharp(), sharp_limit(1 << 20), "tiny limit for a huge face");
        assert_eq!(LodSchedule::claimed(1, 2, &[]).sharp(), 0.75, "kept below level 1 (roughness 1 here)");
    }

    #[test]
    fn claims_do_not_depend_on_order_and_repeats_add_up() {
        let a = LodSchedule::claimed(256, 9, &[(0.45, 1.0), (0.5, 1.5), (0.45, 1.0)]);
        let b = LodSchedule::claimed(256, 9, &[(0.5, 1.5), (0.45, 2.0)]);
        assert_eq!(a, b);
        assert_eq!(a.lod(0.45), 4.0, "two uses of 0.45 (2.0) outweigh one of 0.5 (1.5)");
        let tie = LodSchedule::claimed(256, 9, &[(0.5, 1.0), (0.45, 1.0)]);
        assert_eq!(tie, LodSchedule::claimed(256, 9, &[(0.45, 1.0), (0.5, 1.0)]), "a tie goes the same way in either order");
    }

    #[test]
    fn half_a_step_away_claims_nothing_and_bad_input_is_ignored() {
        // 0.0625 × 8 = 0.5: as far from level 0 as from level 1.
        let s = LodSchedule::claimed(256, 9, &[(0.0625, 1.0), (f32::NAN, 1.0), (0.3, f32::INFINITY)]);
        assert_eq!(s.levels(), LodSchedule::linear(9).levels());
        assert_eq!(LodSchedule::claimed(2, 2, &[(0.3, 1.0)]).levels(), LodSchedule::linear(2).levels(), "no inner level to claim");
        let clamped = LodSchedule::claimed(256, 9, &[(7.0, 1.0), (-1.0, 1.0)]);
        assert_eq!(clamped.levels(), LodSchedule::linear(9).levels(), "clamped to 1 and 0");
        assert_eq!(LodSchedule::claimed(1, 1, &[(0.3, 1.0)]), LodSchedule::linear(1), "one level");
    }

    #[test]
    fn the_room_claims_and_a_metallic_roughness_texture_keeps_the_linear_schedule() {
        let mut scene = crate::scene::builtin::room();
        let pairs = vec![(0, 0); scene.instances.len()];
        let s = LodSchedule::for_probe(&scene, &pairs, 0, 256, 9);
        assert_ne!(s.levels(), LodSchedule::linear(9).levels());
        let ceiling = scene.materials.iter().find(|m| m.name == "ceiling_tiles").expect("the room has a ceiling");
        assert_eq!(s.lod(ceiling.roughness_factor), 7.0, "the ceiling, the largest 0.9 surface, gets its level");
        assert_eq!(LodSchedule::for_probe(&scene, &pairs, 1, 256, 9), LodSchedule::claimed(256, 9, &[]), "no instance samples probe 1");
        scene.materials[0].metallic_roughness_texture = Some(crate::scene::TextureRef { texture: 0, tex_coord: 0 });
        assert_eq!(LodSchedule::for_probe(&scene, &pairs, 0, 256, 9), LodSchedule::linear(9));
    }
}
