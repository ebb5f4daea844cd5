//! The scene loaded on a worker thread while the window keeps drawing.

use super::*;

impl Viewer {
    /// Loads a file (or the built-in scene) on a worker thread; `reframe` resets the camera.
    pub(super) fn start_loading(&mut self, file: Option<PathBuf>, reframe: bool) {
        let mut scene_args = self.args.scene.clone();
        scene_args.file = file.clone();
        let (sender, receiver) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let _ = sender.send(load_scene(&scene_args));
        });
        let path = file.unwrap_or_else(|| PathBuf::from(format!("built-in '{}'", self.args.scene.scene)));
        self.message = format!("loading {}", path.display());
        self.loading = Some(Loading {
            path,
            started: Instant::now(),
            result: receiver,
        });
        self.reframe_on_load = reframe;
    }

    /// Picks up a finished load: uploads the scene, resets the camera if asked.
    pub(super) fn poll_loading(&mut self) {
        let Some(loading) = &self.loading else { return };
        let Ok(result) = loading.result.try_recv() else { return };
        let loading = self.loading.take().expect("checked above");
        let Some(gfx) = &mut self.gfx else { return };
        match result.and_then(|scene| Ok((gfx.renderer.upload(&scene)?, scene))) {
            Ok((scene_gpu, scene)) => {
                let Some(bounds) = scene.framing_sphere() else {
                    self.message = format!("{}: the scene is empty", loading.path.display());
                    return;
                };
                self.bounds = bounds;
                if self.reframe_on_load {
                    let (width, height) = view_size(&gfx.config, self.panel_width_px);
                    self.state.camera = OrbitCamera::framing(&scene, width, height);
                    // The camera of the command line, for the file given there.
                    if let Some(mut view) = self.initial_view.take() {
                        (view.width, view.height) = (width, height);
                        match scene.camera_for(&view, ssrao_core::depth_input::Spelling::Flags) {
                            Ok(camera) => self.state.camera = OrbitCamera::looking(&camera),
                            Err(e) => {
                                self.message = format!("error: {e}");
                                eprintln!("ssrao view: {e}");
                                if self.args.frames.is_some() {
                                    self.failure = Some(crate::common::CliError::Camera(e));
                                }
                            }
                        }
                    }
                }
                self.reframe_on_load = true;
                self.counts = match &scene.molecule {
                    Some(m) => format!("{} atoms, {} chains", m.atoms, m.chains),
                    None => format!(
                        "{} spheres, {} cylinders, {} triangles, {} voxels",
                        scene.spheres.len(),
                        scene.cylinders.len(),
                        scene_gpu.triangles,
                        scene_gpu.voxels
                    ),
                };
                self.scene_label = scene.name.clone();
                gfx.window.set_title(&format!("ssrao - {}", scene.name));
                self.message = format!(
                    "loaded {} in {:.2} s",
                    loading.path.display(),
                    loading.started.elapsed().as_secs_f64()
                );
                self.scene = Some((scene, scene_gpu));
                self.frames_with_scene = 0;
            }
            Err(e) => {
                self.message = format!("error: {e}");
                eprintln!("ssrao view: {e}");
                // A file given on the command line that cannot be read is a failure of the run.
                if self.scene.is_none() && self.args.frames.is_some() {
                    self.failure = Some(e);
                }
            }
        }
    }
}
