//! The documented `AoPass` example, run in every depth convention: standard and reverse Z,
//! perspective (with a far plane or without) and orthographic, against the core kernel.

#[path = "../examples/aopass.rs"]
mod aopass;

#[test]
fn aopass_example_matches_the_core_kernel_in_every_depth_convention() {
    if ssrao_wgpu::GpuContext::new().is_err() && std::env::var("CI").as_deref() != Ok("true") {
        eprintln!("skipping: no GPU adapter");
        return;
    }
    for reverse_z in [false, true] {
        // Orthographic, perspective, perspective without a far plane.
        for (orthographic, infinite_far) in [(true, false), (false, false), (false, true)] {
            let config = aopass::Config {
                reverse_z,
                orthographic,
                infinite_far,
                width: 160,
                height: 120,
            };
            let outcome = aopass::run(config).expect("example runs");
            let occluded = outcome.cpu.data.iter().filter(|&&v| v < 0.8).count();
            assert!(
                occluded > 100,
                "{config:?}: the scene must show occlusion ({occluded} pixels)"
            );
            assert!(
                outcome.agreement >= 0.999,
                "{config:?}: {:.3}% within 2/255, worst {}",
                outcome.agreement * 100.0,
                outcome.worst
            );
        }
    }
}
