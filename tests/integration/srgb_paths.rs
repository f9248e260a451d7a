//! The two ways sRGB gets done (`refllab::srgb`): by sRGB formats (the
//! texture unit decodes, the output attachment encodes) or by the renderer
//! (albedo and emissive held linear in 10 bits, a UNORM output the
//! one-subpass mesh shader encodes). lavapipe takes the second by default;
//! both must give the same picture, within an 8-bit code's rounding.

use refllab::passes::desc::Format;
use refllab::passes::forward::ReflectionMode;
use refllab::render::RenderSettings;
use refllab::vk::ForwardRenderer;

use crate::common::{lavapipe as ctx, ldr_rgb8 as rgb8, mean_flip_rgb8 as flip};

#[test]
fn the_shader_and_the_formats_give_the_same_picture() {
    let ctx = ctx();
    let scene = refllab::load_scene(None).expect("room");
    let (w, h) = (320, 180);
    for reflections in [ReflectionMode::Off, ReflectionMode::Local] {
        let base = RenderSettings { width: w, height: h, probe_size: 64, reflections, ..RenderSettings::default() };
        let mut shader =
            ForwardRenderer::new(&ctx, &scene, &RenderSettings { srgb_in_shader: Some(true), ..base.clone() }).expect("shader");
        let mut formats =
            ForwardRenderer::new(&ctx, &scene, &RenderSettings { srgb_in_shader: Some(false), ..base.clone() }).expect("formats");
        assert_eq!((shader.config().output_format, formats.config().output_format), (Format::Rgba8Unorm, Format::Rgba8Srgb));
        assert!(shader.config().shader_encodes_output() && !formats.config().shader_encodes_output());
        for r in [&shader, &formats] {
            assert!(r.desc.audit().is_empty(), "{}: {:?}", r.desc.name, r.desc.audit());
        }
        let (a, b) = (rgb8(&shader.render(&scene).expect("render")), rgb8(&formats.render(&scene).expect("render")));
        // Rounding only: the 10-bit texel against the 8-bit sRGB one (at most
        // two codes apart in the darkest albedos, src/srgb.rs), the encode
        // polynomial against llvmpipe's own approximation. Measured: 0.56% of
        // the channels more than a code apart in `off`, none more than 4.
        let worst = a.iter().zip(&b).map(|(x, y)| x.abs_diff(*y)).max().unwrap_or(0);
        let off_by_more_than_one = a.iter().zip(&b).filter(|(x, y)| x.abs_diff(**y) > 1).count();
        assert!(worst <= 4, "{reflections:?}: a channel {worst} codes apart");
        assert!(off_by_more_than_one * 100 < a.len(), "{reflections:?}: {off_by_more_than_one} channels more than a code apart");
        // Next to no bias, where a wrong curve or a lost exposure would shift
        // every channel one way. Measured: +0.13 codes in `off`, +0.21 in
        // `local`: llvmpipe's own encoder reads a little low (it differs from
        // the exact curve in about 13% of the room's pixels, the polynomial
        // in under 1%).
        let bias = a.iter().zip(&b).map(|(x, y)| f64::from(*x) - f64::from(*y)).sum::<f64>() / a.len() as f64;
        assert!(bias.abs() < 0.3, "{reflections:?}: mean difference {bias} codes");
        // FLIP sees the one-code noise in the dark floor (0.016 in `off`).
        let e = flip(w, h, &a, &b);
        eprintln!("{reflections:?}: worst {worst} codes, {off_by_more_than_one} channels over one code, bias {bias:.3}, FLIP {e}");
        assert!(e < 0.025, "{reflections:?}: FLIP {e}");
        // Negative control: an output left linear (what a missing encode
        // would write) is far outside that noise.
        let linear: Vec<u8> = b.iter().map(|&c| (refllab::srgb::srgb8_to_linear(c) * 255.0).round() as u8).collect();
        let e2 = flip(w, h, &linear, &b);
        assert!(e2 > 10.0 * e.max(0.001), "{reflections:?}: a linear output only moved FLIP to {e2}");
    }
}

#[test]
fn the_shader_path_keeps_an_srgb_output_where_it_cannot_encode() {
    let ctx = ctx();
    let scene = refllab::load_scene(None).expect("room");
    let base = RenderSettings { width: 64, height: 36, probe_size: 64, srgb_in_shader: Some(true), ..RenderSettings::default() };
    // MSAA resolves the output (averaging encoded values would darken
    // edges), the HDR readback and the tone-map subpass have a subpass that
    // writes linear: each keeps the sRGB output.
    for s in [
        RenderSettings { msaa: 4, ..base.clone() },
        RenderSettings { hdr_readback: true, ..base.clone() },
        RenderSettings { tonemap_subpass: true, ..base.clone() },
    ] {
        let r = ForwardRenderer::new(&ctx, &scene, &s).expect("renderer");
        assert_eq!(r.config().output_format, Format::Rgba8Srgb, "msaa {} hdr {} subpass {}", s.msaa, s.hdr_readback, s.tonemap_subpass);
        assert!(!r.config().shader_encodes_output());
    }
}
