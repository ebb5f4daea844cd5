//! Screenshots of the 3D view at its size or larger, and of the whole window.

use super::*;

impl Viewer {
    /// Renders the four passes at `width` x `height` (`scale` x the window's size) and returns
    /// the images of the shown buffer (what a screenshot writes).
    pub(super) fn capture(&mut self, width: u32, height: u32, scale: u32) -> Result<ImageData, CliError> {
        let (camera, options, guard) = self.guarded_frame(width, height, scale);
        let (Some(gfx), Some((_, scene_gpu))) = (&mut self.gfx, &self.scene) else {
            return Err(CliError::Parameter("nothing to capture yet".into()));
        };
        gfx.renderer
            .render(FrameSource::Scene(scene_gpu), &camera, self.bounds.1, &options)?;
        let frame = gfx.renderer.read_frame()?;
        let gbuffer = || frame.gbuffer.crop(guard, guard, width, height);
        Ok(match self.shown {
            Shown::Final => ImageData::Rgb(ssrao_core::crop_window(
                &frame.color,
                camera.width,
                guard,
                guard,
                width,
                height,
            )),
            Shown::Ao => ImageData::Grey(frame.ao.crop(guard, guard, width, height).data),
            Shown::Depth => ImageData::Grey(crate::commands::render::depth_image(&gbuffer())),
            Shown::Normal => ImageData::DisplayRgb(crate::commands::render::normal_image(&gbuffer())),
        })
    }

    /// Writes a screenshot at `scale` x the 3D view's size.
    pub(super) fn screenshot(&mut self, path: &Path, scale: u32) -> Result<(), CliError> {
        let size = self.view_size();
        let (width, height) = (size.0 * scale.max(1), size.1 * scale.max(1));
        let data = self.capture(width, height, scale.max(1))?;
        write_all(
            &[OutputImage {
                path: path.to_path_buf(),
                width,
                height,
                data,
            }],
            FileFormat::Png,
        )?;
        Ok(())
    }
}

pub(super) fn save_window_capture(
    device: &wgpu::Device,
    buffer: &wgpu::Buffer,
    padded: u32,
    width: u32,
    height: u32,
    format: wgpu::TextureFormat,
    path: &Path,
) -> Result<(), String> {
    let (sender, receiver) = std::sync::mpsc::channel();
    buffer.map_async(wgpu::MapMode::Read, .., move |r| {
        let _ = sender.send(r);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| e.to_string())?;
    receiver.recv().map_err(|e| e.to_string())?.map_err(|e| e.to_string())?;
    let bytes = buffer.get_mapped_range(..).map_err(|e| e.to_string())?.to_vec();
    let bgra = matches!(
        format,
        wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Bgra8UnormSrgb
    );
    let mut rgb = Vec::with_capacity((width * height * 3) as usize);
    for y in 0..height as usize {
        for x in 0..width as usize {
            let i = y * padded as usize + x * 4;
            let px = &bytes[i..i + 4];
            if bgra {
                rgb.extend_from_slice(&[px[2], px[1], px[0]]);
            } else {
                rgb.extend_from_slice(&px[..3]);
            }
        }
    }
    image::RgbImage::from_raw(width, height, rgb)
        .ok_or("size mismatch")?
        .save(path)
        .map_err(|e| e.to_string())
}
