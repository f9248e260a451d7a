use super::*;
use crate::passes::desc::{AttachmentDesc, Format, LoadOp, StoreOp, SubpassDesc};

/// A pass with a stored colour (consumed as `consumer`) and a transient depth.
fn pass(name: &'static str, consumer: Consumer) -> RenderPassDesc {
    RenderPassDesc {
        name,
        views: 1,
        attachments: vec![
            AttachmentDesc {
                name: "color",
                format: Format::Rgba16Float,
                samples: 1,
                load: LoadOp::Clear,
                store: StoreOp::Store,
                transient: false,
                consumer,
            },
            AttachmentDesc {
                name: "depth",
                format: Format::Depth32Float,
                samples: 1,
                load: LoadOp::Clear,
                store: StoreOp::DontCare,
                transient: true,
                consumer: Consumer::None,
            },
        ],
        subpasses: vec![SubpassDesc { name: "s", colors: vec![0], resolves: vec![None], inputs: vec![], depth: Some(1) }],
    }
}

fn reflection_frame() -> Vec<Step> {
    vec![
        Step::render(pass("planar", Consumer::Sampled), &[("planar color", 0), ("planar depth", 1)], &[], 0.5),
        Step { name: "planar mips", kind: StepKind::MipChain { image: "planar color" }, reads: vec![], writes: vec![], scale: 0.5 },
        Step::render(pass("forward", Consumer::Readback), &[("ldr output", 0), ("depth", 1)], &["planar color", "probe cube"], 1.0),
    ]
}

#[test]
fn a_single_pass_frame_has_no_barriers_and_keeps_the_consumer_layouts() {
    let g = FrameGraph::build(vec![Step::from_desc(pass("forward", Consumer::Readback), &[], 1.0)], &[]).unwrap();
    assert_eq!(g.before, vec![vec![]]);
    assert_eq!(g.final_layouts, vec![vec![Layout::TransferSrc, Layout::DepthAttachment]]);
    assert_eq!(g.names(), vec!["forward"]);
}

#[test]
fn reflection_then_mips_then_main_pass_derives_each_handover() {
    let g = FrameGraph::build(reflection_frame(), &["probe cube"]).unwrap();
    // The planar pass leaves its colour in TRANSFER_SRC for the blits ...
    assert_eq!(g.final_layouts[0], vec![Layout::TransferSrc, Layout::DepthAttachment]);
    assert_eq!(
        g.before[1],
        vec![Barrier {
            image: "planar color",
            from: Use::ColorWrite,
            to: Use::MipChain,
            old_layout: Layout::TransferSrc,
            new_layout: Layout::TransferSrc
        }]
    );
    // ... and the main pass waits for the chain, already in SHADER_READ.
    assert_eq!(
        g.before[2],
        vec![Barrier {
            image: "planar color",
            from: Use::MipChain,
            to: Use::Sampled,
            old_layout: Layout::ShaderRead,
            new_layout: Layout::ShaderRead
        }]
    );
    // The imported probe needs no barrier; the main pass's output keeps its readback layout.
    assert_eq!(g.final_layouts[2][0], Layout::TransferSrc);
    assert!(g.before[0].is_empty());
}

#[test]
fn sampling_straight_from_a_render_pass_ends_that_pass_in_shader_read() {
    let steps = vec![
        Step::render(pass("planar", Consumer::Sampled), &[("planar color", 0), ("planar depth", 1)], &[], 0.5),
        Step::render(pass("forward", Consumer::Readback), &[("ldr output", 0), ("depth", 1)], &["planar color"], 1.0),
    ];
    let g = FrameGraph::build(steps, &[]).unwrap();
    assert_eq!(g.final_layouts[0][0], Layout::ShaderRead);
    assert_eq!(g.before[1].len(), 1);
    assert_eq!((g.before[1][0].from, g.before[1][0].to), (Use::ColorWrite, Use::Sampled));
}

#[test]
fn reading_an_image_nobody_wrote_is_an_error() {
    // Negative control first: the same frame with the import declared builds.
    assert!(FrameGraph::build(reflection_frame(), &["probe cube"]).is_ok());
    assert_eq!(FrameGraph::build(reflection_frame(), &[]), Err(GraphError::ReadBeforeWrite { step: "forward", image: "probe cube" }));
    // Reading before the writer (order matters, not presence).
    let mut steps = reflection_frame();
    steps.swap(0, 2);
    assert!(matches!(
        FrameGraph::build(steps, &["probe cube"]),
        Err(GraphError::ReadBeforeWrite { step: "forward", image: "planar color" })
    ));
    // A mip chain of an image nobody rendered.
    let steps = vec![Step { name: "mips", kind: StepKind::MipChain { image: "x" }, reads: vec![], writes: vec![], scale: 1.0 }];
    assert_eq!(FrameGraph::build(steps, &[]), Err(GraphError::ReadBeforeWrite { step: "mips", image: "x" }));
}

#[test]
fn sampling_an_attachment_that_is_not_stored_for_sampling_is_an_error() {
    let steps = vec![
        Step::render(pass("planar", Consumer::Readback), &[("planar color", 0)], &[], 0.5),
        Step::render(pass("forward", Consumer::Readback), &[("ldr output", 0)], &["planar color"], 1.0),
    ];
    assert_eq!(FrameGraph::build(steps, &[]), Err(GraphError::NotSampled { step: "forward", image: "planar color", writer: "planar" }));
}

#[test]
fn bad_attachments_and_duplicate_names_are_refused() {
    let steps = vec![Step::render(pass("a", Consumer::Readback), &[("x", 5)], &[], 1.0)];
    assert_eq!(FrameGraph::build(steps, &[]), Err(GraphError::NoSuchAttachment { step: "a", image: "x", attachment: 5 }));
    let steps = vec![Step::from_desc(pass("a", Consumer::Readback), &[], 1.0), Step::from_desc(pass("a", Consumer::Readback), &[], 1.0)];
    assert_eq!(FrameGraph::build(steps, &[]), Err(GraphError::DuplicateName("a")));
}

#[test]
fn a_second_write_in_one_frame_waits_for_the_first() {
    let steps = vec![
        Step::render(pass("a", Consumer::Readback), &[("x", 0)], &[], 1.0),
        Step::render(pass("b", Consumer::Readback), &[("x", 0)], &[], 1.0),
    ];
    let g = FrameGraph::build(steps, &[]).unwrap();
    assert_eq!(g.before[1].len(), 1);
    assert_eq!((g.before[1][0].from, g.before[1][0].to), (Use::ColorWrite, Use::ColorWrite));
}
