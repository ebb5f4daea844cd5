//! One frame: the panel, the 3D view rendered at its scale, the display pass and egui into the window.

use super::capture::save_window_capture;
use super::*;

impl Viewer {
    pub(super) fn draw(&mut self, event_loop: &ActiveEventLoop) {
        let now = Instant::now();
        let dt = (now - self.last_frame).as_secs_f32();
        self.last_frame = now;
        if dt > 0.0 {
            self.fps = if self.fps == 0.0 {
                1.0 / dt
            } else {
                self.fps * 0.9 + 0.1 / dt
            };
        }
        self.apply_fly_keys(dt);
        // The panel first: the width it takes this frame decides the 3D view's.
        let Some(gfx) = &mut self.gfx else { return };
        let raw_input = gfx.egui_state.take_egui_input(&gfx.window);
        let egui_ctx = gfx.egui_ctx.clone();
        let mut actions = panel::Actions::default();
        let full_output = egui_ctx.run_ui(raw_input, |ui| {
            actions = panel::show(ui, self);
        });
        if self.panel_open {
            self.panel_width_px = actions.panel_width_px.unwrap_or(self.panel_width_px);
        }
        // After the panel, so that a scene framed on load fits the view beside it.
        self.poll_loading();
        let (view_width, view_height) = self.view_size();
        let (width, height) = self.frame_size();
        let camera = self.frame_camera(width, height);
        // The note's adaptive radius, at the view centre: recomputed every frame.
        let centre_depth = (Vec3::from(self.state.camera.target) - camera.eye).length();
        let radius = ssrao_core::integration_radius(&self.state.ao, &camera, self.bounds.1, centre_depth);
        self.radius_readout = format!(
            "radius at the view centre: {} world, {:.1} px",
            crate::common::length(radius.world),
            radius.pixels
        );
        let (guarded_camera, options, guard) = self.guarded_frame(width, height, 1);
        let mut depth_range = (0.0f32, 1.0f32);
        if let (Some(gfx), Some((_, scene_gpu))) = (&mut self.gfx, &self.scene) {
            match gfx
                .renderer
                .render(FrameSource::Scene(scene_gpu), &guarded_camera, self.bounds.1, &options)
            {
                Ok(t) => self.timings = t,
                Err(e) => self.message = format!("error: {e}"),
            }
            let eye_to_center = camera.eye.distance(self.bounds.0);
            depth_range = (
                (eye_to_center - self.bounds.1).max(camera.near),
                eye_to_center + self.bounds.1,
            );
            self.frames_with_scene += 1;
        }
        let done = self.done_frames();
        let view_left = self.panel_width_px;
        let Some(gfx) = &mut self.gfx else { return };
        let egui::FullOutput {
            platform_output,
            mut textures_delta,
            shapes,
            pixels_per_point,
            ..
        } = full_output;
        gfx.egui_state.handle_platform_output(&gfx.window, platform_output);
        let paint_jobs = gfx.egui_ctx.tessellate(shapes, pixels_per_point);
        let device = gfx.renderer.ctx.device.clone();
        let queue = gfx.renderer.ctx.queue.clone();
        for (id, deltas) in textures_delta.set.drain() {
            for delta in &deltas {
                gfx.egui_renderer.update_texture(&device, &queue, id, delta);
            }
        }
        let frame = match gfx.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(frame) | wgpu::CurrentSurfaceTexture::Suboptimal(frame) => frame,
            _ => {
                gfx.surface.configure(&device, &gfx.config);
                // Textures freed this frame are freed now; uploads were applied above.
                for id in textures_delta.free.drain() {
                    gfx.egui_renderer.free_texture(&id);
                }
                return;
            }
        };
        let view = frame.texture.create_view(&Default::default());
        let (window_width, window_height) = (gfx.config.width, gfx.config.height);
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [window_width, window_height],
            pixels_per_point,
        };
        let mut encoder = device.create_command_encoder(&Default::default());
        let extra = gfx
            .egui_renderer
            .update_buffers(&device, &queue, &mut encoder, &paint_jobs, &screen);
        let blit_group = match (
            gfx.renderer.color_view(),
            gfx.renderer.ao_view(),
            gfx.renderer.targets(),
        ) {
            (Some(color), Some(ao), Some(targets))
                if targets.width == width + 2 * guard && targets.height == height + 2 * guard =>
            {
                // Frame pixels per window pixel: the frame fills the view whatever its scale.
                let uniforms = blit::BlitUniforms {
                    mode: blit::shown_code(self.shown),
                    depth_min: depth_range.0,
                    depth_max: depth_range.1,
                    guard,
                    view_left,
                    frame_per_view_x: width as f32 / view_width as f32,
                    frame_per_view_y: height as f32 / view_height as f32,
                    _pad0: 0,
                };
                queue.write_buffer(&gfx.blit_uniforms, 0, bytemuck::bytes_of(&uniforms));
                let entries = [
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: gfx.blit_uniforms.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: wgpu::BindingResource::TextureView(color),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: wgpu::BindingResource::TextureView(ao),
                    },
                    wgpu::BindGroupEntry {
                        binding: 3,
                        resource: wgpu::BindingResource::TextureView(&targets.views[0]),
                    },
                    wgpu::BindGroupEntry {
                        binding: 4,
                        resource: wgpu::BindingResource::TextureView(&targets.views[2]),
                    },
                ];
                Some(device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("ssrao blit"),
                    layout: &gfx.blit_layout,
                    entries: &entries,
                }))
            }
            _ => None,
        };
        {
            let mut pass = encoder
                .begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("ssrao window"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color::WHITE),
                            store: wgpu::StoreOp::Store,
                        },
                    })],
                    depth_stencil_attachment: None,
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                })
                .forget_lifetime();
            if let Some(group) = &blit_group {
                // The 3D view right of the panel; egui draws over the whole window after it.
                pass.set_viewport(view_left as f32, 0.0, view_width as f32, view_height as f32, 0.0, 1.0);
                pass.set_pipeline(&gfx.blit_pipeline);
                pass.set_bind_group(0, group, &[]);
                pass.draw(0..3, 0..1);
                pass.set_viewport(0.0, 0.0, window_width as f32, window_height as f32, 0.0, 1.0);
            }
            gfx.egui_renderer.render(&mut pass, &paint_jobs, &screen);
        }
        let window_shot = self.args.window_screenshot.clone().filter(|_| done);
        let capture_buffer = window_shot.as_ref().filter(|_| gfx.window_capture).map(|_| {
            let padded = (window_width * 4).div_ceil(256) * 256;
            let buffer = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("ssrao window capture"),
                size: padded as u64 * window_height as u64,
                usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                mapped_at_creation: false,
            });
            encoder.copy_texture_to_buffer(
                frame.texture.as_image_copy(),
                wgpu::TexelCopyBufferInfo {
                    buffer: &buffer,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: 0,
                        bytes_per_row: Some(padded),
                        rows_per_image: Some(window_height),
                    },
                },
                frame.texture.size(),
            );
            (buffer, padded)
        });
        queue.submit(extra.into_iter().chain([encoder.finish()]));
        if let (Some(path), Some((buffer, padded))) = (&window_shot, capture_buffer) {
            if let Err(e) = save_window_capture(
                &device,
                &buffer,
                padded,
                window_width,
                window_height,
                gfx.config.format,
                path,
            ) {
                eprintln!("ssrao view: window screenshot: {e}");
            }
        }
        gfx.window.pre_present_notify();
        queue.present(frame);
        for id in textures_delta.free.drain() {
            gfx.egui_renderer.free_texture(&id);
        }
        self.handle_actions(actions);
        if let Some((path, scale)) = self.pending_screenshot.take() {
            match self.screenshot(&path, scale) {
                Ok(()) => {
                    self.message = format!("wrote {}", path.display());
                    crate::output::say!("ssrao view: wrote {}", path.display());
                }
                Err(e) => self.message = format!("error: {e}"),
            }
        }
        if self.done_frames() {
            if let Some(path) = self.args.screenshot.clone() {
                if let Err(e) = self.screenshot(&path, self.args.screenshot_scale) {
                    self.failure = Some(e);
                } else {
                    crate::output::say!("ssrao view: wrote {}", path.display());
                }
            }
            event_loop.exit();
        }
        if self.failure.is_some() {
            event_loop.exit();
        }
    }
}
