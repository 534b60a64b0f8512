//! Full-screen passes: one triangle covering the target (`fullscreen_triangle` in common.wgsl),
//! a fragment shader per pixel. The resolve, upsample and display passes are all this shape.

/// A pipeline drawing `entry` of `module` over a whole `format` target (vertex stage `vs_main`).
pub fn fullscreen_pipeline(
    gpu: &crate::gpu::Gpu,
    label: &str,
    module: &wgpu::ShaderModule,
    layout: Option<&wgpu::PipelineLayout>,
    entry: &str,
    constants: &[(&str, f64)],
    format: wgpu::TextureFormat,
) -> wgpu::RenderPipeline {
    crate::gpu::cache::render_pipeline(
        gpu,
        &wgpu::RenderPipelineDescriptor {
            label: Some(label),
            layout,
            vertex: wgpu::VertexState {
                module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: Default::default(),
            depth_stencil: None,
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module,
                entry_point: Some(entry),
                compilation_options: wgpu::PipelineCompilationOptions { constants, ..Default::default() },
                targets: &[Some(format.into())],
            }),
            multiview_mask: None,
            cache: None,
        },
    )
}

/// Record one full-screen draw of `pipeline` with bind group 0 `bind` into `target` (cleared
/// first).
pub fn draw_fullscreen(
    encoder: &mut wgpu::CommandEncoder,
    label: &str,
    target: &wgpu::TextureView,
    pipeline: &wgpu::RenderPipeline,
    bind: &wgpu::BindGroup,
    timestamp_writes: Option<wgpu::RenderPassTimestampWrites<'_>>,
) {
    let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: target,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations { load: wgpu::LoadOp::Clear(wgpu::Color::BLACK), store: wgpu::StoreOp::Store },
        })],
        depth_stencil_attachment: None,
        timestamp_writes,
        occlusion_query_set: None,
        multiview_mask: None,
    });
    pass.set_pipeline(pipeline);
    pass.set_bind_group(0, bind, &[]);
    pass.draw(0..3, 0..1);
}

/// A full-screen pass reading one texture by `textureLoad` at `binding` of group 0 (`source`,
/// non-filterable float, multisampled or not): `entry` of shader `shader`, with `constants`,
/// into a `format` target. Returns the pipeline and its bind group.
pub fn texture_pass(
    gpu: &crate::gpu::Gpu,
    shader: &str,
    entry: &str,
    (binding, source, multisampled): (u32, &wgpu::TextureView, bool),
    constants: &[(&str, f64)],
    format: wgpu::TextureFormat,
) -> (wgpu::RenderPipeline, wgpu::BindGroup) {
    let layout = crate::gpu::cache::bind_group_layout(
        gpu,
        &wgpu::BindGroupLayoutDescriptor {
            label: Some(shader),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Texture {
                    // textureLoad only: rgba32float need not be filterable
                    sample_type: wgpu::TextureSampleType::Float { filterable: false },
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled,
                },
                count: None,
            }],
        },
    );
    let bind = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(shader),
        layout: &layout,
        entries: &[wgpu::BindGroupEntry { binding, resource: wgpu::BindingResource::TextureView(source) }],
    });
    let module = crate::gpu::shader_module(gpu, shader, format);
    let pipeline_layout = crate::gpu::cache::pipeline_layout(
        gpu,
        &wgpu::PipelineLayoutDescriptor {
            label: Some(shader),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        },
    );
    (fullscreen_pipeline(gpu, shader, &module, Some(&pipeline_layout), entry, constants, format), bind)
}
