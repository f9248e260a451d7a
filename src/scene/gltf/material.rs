//! glTF materials, textures, samplers and images to scene types.
//!
//! Why textures are keyed by (image, colour space, sampler): the GPU side
//! creates one view per colour space (an sRGB and a UNORM view of the same
//! bytes are different formats) and one sampler per state, so one glTF image
//! used as both base colour and, say, occlusion becomes two [`Texture`]s
//! sharing one decoded [`Image`]. Everything is converted on first use only:
//! an unused material with a broken or WebP image does not stop the scene.

use std::collections::HashMap;

use gltf::json;
use json::texture::{MagFilter, MinFilter, WrappingMode};
use json::validation::Checked;

use super::source::Source;
use crate::scene::{
    AlphaMode, ColorSpace, Filter, Material, SamplerDesc, SceneError, SceneWarning, Texture, TextureRef, Wrap, validate::unit_factor,
};

/// Texture-source extensions whose images we cannot decode.
const IMAGE_EXTENSIONS: &[&str] = &["EXT_texture_webp", "KHR_texture_basisu", "MSFT_texture_dds", "EXT_texture_avif"];

#[derive(Default)]
pub struct Materials {
    by_gltf: HashMap<usize, usize>,
    default: Option<usize>,
    by_key: HashMap<(usize, ColorSpace, SamplerDesc), usize>,
    images_by_gltf: HashMap<usize, usize>,
    pub materials: Vec<Material>,
    pub textures: Vec<Texture>,
    pub images: Vec<crate::scene::Image>,
}

impl Materials {
    /// The scene material for glTF material `gltf` (`None`: the default
    /// material, appended once).
    pub fn index(&mut self, src: &mut Source, gltf: Option<usize>, warnings: &mut Vec<SceneWarning>) -> Result<usize, SceneError> {
        let Some(g) = gltf else {
            let next = self.materials.len();
            return Ok(*self.default.get_or_insert_with(|| {
                self.materials.push(Material::default());
                next
            }));
        };
        if let Some(&i) = self.by_gltf.get(&g) {
            return Ok(i);
        }
        let m = self.convert(src, g, warnings)?;
        self.materials.push(m);
        let i = self.materials.len() - 1;
        self.by_gltf.insert(g, i);
        Ok(i)
    }

    fn convert(&mut self, src: &mut Source, g: usize, warnings: &mut Vec<SceneWarning>) -> Result<Material, SceneError> {
        let ptr = format!("/materials/{g}");
        let Some(m) = src.root.materials.get(g).cloned() else {
            return Err(src.err(&ptr, "material does not exist"));
        };
        let pbr = &m.pbr_metallic_roughness;
        let info = |t: &Option<json::texture::Info>| t.as_ref().map(|t| (t.index.value(), t.tex_coord));
        let pptr = format!("{ptr}/pbrMetallicRoughness");
        let base_color_texture =
            self.texture(src, info(&pbr.base_color_texture), ColorSpace::Srgb, &format!("{pptr}/baseColorTexture"), warnings)?;
        let metallic_roughness_texture = self.texture(
            src,
            info(&pbr.metallic_roughness_texture),
            ColorSpace::Linear,
            &format!("{pptr}/metallicRoughnessTexture"),
            warnings,
        )?;
        let normal = m.normal_texture.as_ref().map(|t| (t.index.value(), t.tex_coord));
        let normal_texture = self.texture(src, normal, ColorSpace::Linear, &format!("{ptr}/normalTexture"), warnings)?;
        let occlusion = m.occlusion_texture.as_ref().map(|t| (t.index.value(), t.tex_coord));
        let occlusion_texture = self.texture(src, occlusion, ColorSpace::Linear, &format!("{ptr}/occlusionTexture"), warnings)?;
        let emissive_texture =
            self.texture(src, info(&m.emissive_texture), ColorSpace::Srgb, &format!("{ptr}/emissiveTexture"), warnings)?;

        let strength = m.extensions.as_ref().and_then(|e| e.emissive_strength.as_ref()).map_or(1.0, |s| s.emissive_strength.0);
        let strength = if strength.is_finite() && strength >= 0.0 {
            strength
        } else {
            super::warn(
                warnings,
                &src.file,
                &format!("{ptr}/extensions/KHR_materials_emissive_strength"),
                format!("emissiveStrength {strength} ignored"),
            );
            1.0
        };
        let emissive_factor = m.emissive_factor.0.map(|c| unit_factor(c, 0.0) * strength);
        let alpha_mode = match m.alpha_mode {
            Checked::Valid(json::material::AlphaMode::Opaque) => AlphaMode::Opaque,
            Checked::Valid(json::material::AlphaMode::Mask) => AlphaMode::Mask,
            Checked::Valid(json::material::AlphaMode::Blend) => AlphaMode::Blend,
            Checked::Invalid => return Err(src.err(format!("{ptr}/alphaMode"), "unknown alphaMode")),
        };
        let cutoff = m.alpha_cutoff.map_or(0.5, |c| c.0);
        let alpha_cutoff = if cutoff.is_finite() && cutoff >= 0.0 { cutoff } else { 0.5 };
        let normal_scale = m.normal_texture.as_ref().map_or(1.0, |t| t.scale);
        Ok(Material {
            name: m.name.clone().unwrap_or_else(|| ptr.clone()),
            base_color_factor: pbr.base_color_factor.0.map(|c| unit_factor(c, 1.0)),
            base_color_texture,
            metallic_factor: unit_factor(pbr.metallic_factor.0, 1.0),
            roughness_factor: unit_factor(pbr.roughness_factor.0, 1.0),
            metallic_roughness_texture,
            normal_texture,
            normal_scale: if normal_scale.is_finite() { normal_scale } else { 1.0 },
            occlusion_texture,
            occlusion_strength: m.occlusion_texture.as_ref().map_or(1.0, |t| unit_factor(t.strength.0, 1.0)),
            emissive_factor,
            emissive_texture,
            alpha_mode,
            alpha_cutoff,
            double_sided: m.double_sided,
            reflection: reflection(m.extras.as_deref().map(|r| r.get()), &ptr, &src.file, warnings),
        })
    }

    fn texture(
        &mut self,
        src: &mut Source,
        info: Option<(usize, u32)>,
        space: ColorSpace,
        ptr: &str,
        warnings: &mut Vec<SceneWarning>,
    ) -> Result<Option<TextureRef>, SceneError> {
        let Some((t, tex_coord)) = info else { return Ok(None) };
        if tex_coord != 0 {
            super::warn(
                warnings,
                &src.file,
                &format!("{ptr}/texCoord"),
                format!("TEXCOORD_{tex_coord} is not rendered; TEXCOORD_0 is used instead"),
            );
        }
        let tptr = format!("/textures/{t}");
        let Some(tex) = src.root.textures.get(t) else {
            return Err(src.err(format!("{ptr}/index"), format!("texture {t} does not exist")));
        };
        let image = tex.source.value();
        if image == u32::MAX as usize || image >= src.root.images.len() {
            let ext = tex.extensions.as_ref().and_then(|e| e.others.keys().find(|k| IMAGE_EXTENSIONS.contains(&k.as_str())).cloned());
            let problem = match ext {
                Some(e) => format!("texture's only image source is {e}, which is not supported (PNG and JPEG only)"),
                None => "texture has no image source".into(),
            };
            return Err(src.err(format!("{tptr}/source"), problem));
        }
        let sampler = match tex.sampler {
            None => SamplerDesc::default(),
            Some(s) => match src.root.samplers.get(s.value()) {
                Some(s) => sampler_desc(s),
                None => return Err(src.err(format!("{tptr}/sampler"), format!("sampler {} does not exist", s.value()))),
            },
        };
        if let Some(&i) = self.by_key.get(&(image, space, sampler)) {
            return Ok(Some(TextureRef { texture: i, tex_coord }));
        }
        let scene_image = match self.images_by_gltf.get(&image) {
            Some(&i) => i,
            None => {
                self.images.push(src.image(image)?);
                let i = self.images.len() - 1;
                self.images_by_gltf.insert(image, i);
                i
            }
        };
        self.textures.push(Texture { image: scene_image, color_space: space, sampler });
        let i = self.textures.len() - 1;
        self.by_key.insert((image, space, sampler), i);
        Ok(Some(TextureRef { texture: i, tex_coord }))
    }
}

/// glTF sampler to renderer terms. glTF leaves undefined filters to the
/// implementation; ours is trilinear.
pub fn sampler_desc(s: &json::texture::Sampler) -> SamplerDesc {
    let d = SamplerDesc::default();
    let mag = match s.mag_filter {
        Some(Checked::Valid(MagFilter::Nearest)) => Filter::Nearest,
        _ => Filter::Linear,
    };
    let (min, mipmap) = match s.min_filter {
        Some(Checked::Valid(MinFilter::Nearest)) => (Filter::Nearest, None),
        Some(Checked::Valid(MinFilter::Linear)) => (Filter::Linear, None),
        Some(Checked::Valid(MinFilter::NearestMipmapNearest)) => (Filter::Nearest, Some(Filter::Nearest)),
        Some(Checked::Valid(MinFilter::LinearMipmapNearest)) => (Filter::Linear, Some(Filter::Nearest)),
        Some(Checked::Valid(MinFilter::NearestMipmapLinear)) => (Filter::Nearest, Some(Filter::Linear)),
        Some(Checked::Valid(MinFilter::LinearMipmapLinear)) => (Filter::Linear, Some(Filter::Linear)),
        _ => (d.min, d.mipmap),
    };
    let wrap = |w: Checked<WrappingMode>| match w {
        Checked::Valid(WrappingMode::ClampToEdge) => Wrap::ClampToEdge,
        Checked::Valid(WrappingMode::MirroredRepeat) => Wrap::MirroredRepeat,
        _ => Wrap::Repeat,
    };
    SamplerDesc { mag, min, mipmap, wrap_u: wrap(s.wrap_s), wrap_v: wrap(s.wrap_t) }
}

/// `extras.refllab.reflection`, clamped to 0..1. Anything else in extras is
/// the exporter's business and ignored.
pub fn reflection(extras: Option<&str>, ptr: &str, file: &str, warnings: &mut Vec<SceneWarning>) -> Option<f32> {
    let value: serde_json::Value = serde_json::from_str(extras?).ok()?;
    let r = value.get("refllab")?.get("reflection")?;
    match r.as_f64().map(|x| x as f32).filter(|x| x.is_finite()) {
        Some(x) => Some(x.clamp(0.0, 1.0)),
        None => {
            super::warn(
                warnings,
                file,
                &format!("{ptr}/extras/refllab/reflection"),
                format!("reflection must be a number, found {r}; ignored"),
            );
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sampler(j: &str) -> SamplerDesc {
        sampler_desc(&serde_json::from_str(j).unwrap())
    }

    #[test]
    fn sampler_filters_and_wraps() {
        assert_eq!(sampler("{}"), SamplerDesc::default());
        let s = sampler(r#"{"magFilter":9728,"minFilter":9729,"wrapS":33071,"wrapT":33648}"#);
        assert_eq!(
            s,
            SamplerDesc {
                mag: Filter::Nearest,
                min: Filter::Linear,
                mipmap: None,
                wrap_u: Wrap::ClampToEdge,
                wrap_v: Wrap::MirroredRepeat
            }
        );
        let s = sampler(r#"{"minFilter":9986}"#);
        assert_eq!((s.min, s.mipmap), (Filter::Nearest, Some(Filter::Linear)));
        let s = sampler(r#"{"minFilter":9985}"#);
        assert_eq!((s.min, s.mipmap), (Filter::Linear, Some(Filter::Nearest)));
    }

    #[test]
    fn reflection_extras_are_clamped() {
        let mut w = Vec::new();
        assert_eq!(reflection(Some(r#"{"refllab":{"reflection":0.25}}"#), "/materials/0", "f", &mut w), Some(0.25));
        assert_eq!(reflection(Some(r#"{"refllab":{"reflection":3}}"#), "/materials/0", "f", &mut w), Some(1.0));
        assert_eq!(reflection(Some(r#"{"refllab":{"reflection":-1}}"#), "/materials/0", "f", &mut w), Some(0.0));
        assert_eq!(reflection(Some(r#"{"other":1}"#), "/materials/0", "f", &mut w), None);
        assert_eq!(reflection(Some("7"), "/materials/0", "f", &mut w), None);
        assert!(w.is_empty());
        assert_eq!(reflection(Some(r#"{"refllab":{"reflection":"lots"}}"#), "/materials/0", "f", &mut w), None);
        assert_eq!(w.len(), 1);
    }
}
