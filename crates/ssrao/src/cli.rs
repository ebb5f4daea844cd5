//! The command line: `ssrao` and its subcommands, each defined with its command
//! (`crate::commands`, `crate::view`) over the shared argument groups of `crate::args`. Flags
//! that refine a preset are optional: the help text states the `default` preset's value, and a
//! test checks those statements against `Preset::Default`.

use crate::commands::ao::BuffersArgs;
use crate::commands::bake::BakeArgs;
use crate::commands::bench::BenchArgs;
use crate::commands::eval::EvalArgs;
use crate::commands::reference::ReferenceArgs;
use crate::commands::render::RenderArgs;
use crate::view::args::ViewerArgs;
use clap::{Parser, Subcommand};

/// Screen-space ray-cast ambient occlusion (Varetto 2009).
#[derive(Debug, Parser)]
#[command(name = "ssrao", version, about, long_about = None)]
pub struct Cli {
    /// What to do; without one, `ssrao` renders the default scene to ssrao.png.
    #[command(subcommand)]
    pub command: Option<Command>,
    /// Print the full report: the scene, camera and parameters, the backend chosen, timings.
    /// Without it a command prints one line per file it writes (and its results: eval's
    /// metrics, bench's table), and warnings.
    #[arg(short, long, global = true)]
    pub verbose: bool,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Render a scene or file with ambient occlusion to an image (GPU, or CPU without one).
    Render(RenderArgs),
    /// Ray-traced reference AO (Monte Carlo, hard cutoff at the world radius).
    Reference(ReferenceArgs),
    /// Screen-space AO against the reference: MAE, RMSE, bias, SSIM, heat map.
    Eval(EvalArgs),
    /// Time the passes over scenes x presets x sizes x backends: table and JSON.
    Bench(BenchArgs),
    /// The interactive viewer: a window with every parameter in a panel (a GPU adapter, or a
    /// software one such as lavapipe).
    View(ViewerArgs),
    /// AO from another renderer's depth (and normal) images, on the CPU.
    Ao(BuffersArgs),
    /// AO baked into a mesh's vertices or a molecule's atoms from many views (PLY, OBJ, GLB,
    /// PDB B-factors, CSV).
    Bake(BakeArgs),
}

#[cfg(test)]
mod tests {
    use super::*;
    use ssrao_core::params::RadiusMode;
    use ssrao_core::Preset;

    use clap::CommandFactory;

    /// The help text's "[default preset: X]" claims must match `Preset::Default`.
    #[test]
    fn help_defaults_match_the_default_preset() {
        let p = Preset::Default.params();
        let expect: &[(&str, String)] = &[
            ("directions", p.directions.to_string()),
            ("rotate", p.rotate_per_pixel.to_string()),
            ("steps", p.steps.to_string()),
            ("step_px", p.step_px.to_string()),
            ("step_growth", p.step_growth.to_string()),
            (
                "radius_fraction",
                match p.radius {
                    RadiusMode::ObjectFraction(f) => f.to_string(),
                    other => panic!("default radius mode changed: {other:?}"),
                },
            ),
            ("max_radius_px", p.max_radius_px.to_string()),
            ("clamp_reference_height", p.clamp_reference_height.to_string()),
            ("falloff_target", p.falloff_target.to_string()),
            ("min_cos_angle", p.min_cos_angle.to_string()),
            ("thickness", p.thickness.to_string()),
            ("depth_ratio", p.depth_ratio.to_string()),
            ("occlusion_factor", p.occlusion_factor.to_string()),
        ];
        let command = Cli::command();
        let render = command.find_subcommand("render").unwrap();
        for (id, value) in expect {
            let arg = render.get_arguments().find(|a| a.get_id() == *id).unwrap();
            let help = arg.get_help().unwrap().to_string();
            assert!(
                help.contains(&format!("[default preset: {value}]")),
                "--{id}: help '{help}' should state {value}"
            );
        }
        assert_eq!(RenderArgs::defaults().ao.ao_params(), p);
    }

    /// An on/off knob is a switch: `--rotate` on, `--no-rotate` off, `--rotate=BOOL` either,
    /// and both switches at once a usage error.
    #[test]
    fn on_off_knobs_are_switches() {
        let rotate = |args: &[&str]| -> Result<bool, clap::Error> {
            let cli = Cli::try_parse_from(["ssrao", "render", "--preset", "author"].iter().chain(args))?;
            let Some(Command::Render(render)) = cli.command else {
                panic!("a render")
            };
            Ok(render.ao.ao_params().rotate_per_pixel)
        };
        // The author preset does not rotate; the default one does.
        assert!(!rotate(&[]).unwrap());
        assert!(rotate(&["--rotate"]).unwrap());
        assert!(rotate(&["--rotate=true"]).unwrap());
        let cli = Cli::try_parse_from(["ssrao", "render", "--no-rotate"]).unwrap();
        let Some(Command::Render(render)) = cli.command else {
            panic!("a render")
        };
        assert!(!render.ao.ao_params().rotate_per_pixel);
        assert!(!rotate(&["--rotate=false"]).unwrap());
        assert!(rotate(&["--rotate", "--no-rotate"]).is_err());
    }
}
