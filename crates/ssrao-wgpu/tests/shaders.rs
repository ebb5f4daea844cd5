//! The shaders checked without a GPU: every WGSL module the crate builds parses and validates
//! with naga; every uniform struct's WGSL layout (as naga lays it out) is its Rust layout, field
//! by field; enum knobs are compared with named constants, not bare numbers; and every CPU
//! function, type or constant a shader comment names as its twin exists in the workspace.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

fn parse(name: &str, source: &str) -> naga::Module {
    naga::front::wgsl::parse_str(source).unwrap_or_else(|error| {
        panic!("{name}: {}", error.emit_to_string(source));
    })
}

#[test]
fn every_module_parses_and_validates() {
    let modules = ssrao_wgpu::shaders::all_modules();
    assert!(modules.len() >= 9, "{} modules", modules.len());
    for (name, source) in modules {
        let module = parse(name, &source);
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
            .validate(&module)
            .unwrap_or_else(|error| panic!("{name}: {}", error.emit_to_string(&source)));
        assert!(!module.entry_points.is_empty(), "{name} has no entry point");
    }
}

#[test]
fn an_invalid_module_is_refused() {
    // The check above can fail: a type error and an unknown name are caught.
    let bad = "fn f() -> f32 { return 1u; }";
    let module = parse("bad", bad);
    let result = naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
        .validate(&module);
    assert!(result.is_err());
    assert!(naga::front::wgsl::parse_str("fn f() -> f32 { return missing; }").is_err());
}

#[test]
fn every_uniform_struct_has_its_rust_layout() {
    // Every struct declaration of every module, laid out by naga.
    let mut layouts: HashMap<String, (Vec<(String, u32)>, u32)> = HashMap::new();
    for (name, source) in ssrao_wgpu::shaders::all_modules() {
        let module = parse(name, &source);
        for (_, ty) in module.types.iter() {
            if let (Some(type_name), naga::TypeInner::Struct { members, span }) = (&ty.name, &ty.inner) {
                let fields = members
                    .iter()
                    .map(|m| (m.name.clone().unwrap_or_default(), m.offset))
                    .collect();
                layouts.insert(type_name.clone(), (fields, *span));
            }
        }
    }
    let uniforms = ssrao_wgpu::uniform_layouts();
    assert!(uniforms.len() >= 7);
    for ssrao_wgpu::layout::StructLayout { name, fields, size } in uniforms {
        let (wgsl_fields, span) = layouts
            .get(name)
            .unwrap_or_else(|| panic!("{name} is declared in no module"));
        assert_eq!(wgsl_fields.len(), fields.len(), "{name}: fields");
        for ((wgsl_name, wgsl_offset), (rust_name, _, rust_offset)) in wgsl_fields.iter().zip(fields.iter()) {
            assert_eq!(wgsl_name, rust_name, "{name}");
            assert_eq!(
                *wgsl_offset as usize, *rust_offset,
                "{name}.{rust_name}: WGSL and Rust offsets"
            );
        }
        assert_eq!(*span as usize, size, "{name}: WGSL and Rust sizes");
    }
}

/// The crate's WGSL files and the viewer's, by path.
fn wgsl_files() -> Vec<(String, String)> {
    let mut files: Vec<(String, String)> = ssrao_wgpu::shaders::files()
        .into_iter()
        .map(|(path, text)| (format!("ssrao-wgpu/src/shaders/{path}"), text.to_string()))
        .collect();
    let blit = workspace().join("crates/ssrao/src/view/blit.wgsl");
    files.push((
        "ssrao/src/view/blit.wgsl".into(),
        std::fs::read_to_string(blit).unwrap(),
    ));
    files
}

#[test]
fn enum_knobs_are_compared_with_named_constants() {
    // The uniform fields holding enum codes (`layout::gpu_enum!`): a comparison or a switch
    // case with a bare number would silently follow a renumbering wrongly.
    let fields = [
        "estimator",
        "radius_mode",
        "term",
        "normalization",
        "mapping",
        "space",
        "normal_source",
        "mode",
    ];
    for (path, text) in wgsl_files() {
        let mut in_switch = None;
        for (number, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            for field in fields {
                for pattern in [format!("u.{field} == "), format!("u.{field} != ")] {
                    if let Some(at) = code.find(&pattern) {
                        let rest = &code[at + pattern.len()..];
                        assert!(
                            !rest.starts_with(|c: char| c.is_ascii_digit()),
                            "{path}:{}: u.{field} compared with a number: {line}",
                            number + 1
                        );
                    }
                }
                if code.contains(&format!("switch u.{field}")) {
                    in_switch = Some(field);
                }
            }
            if let Some(field) = in_switch {
                let trimmed = code.trim_start();
                assert!(
                    !(trimmed.starts_with("case ") && trimmed[5..].starts_with(|c: char| c.is_ascii_digit())),
                    "{path}:{}: a case of u.{field} by number: {line}",
                    number + 1
                );
                if trimmed.starts_with("default") {
                    in_switch = None;
                }
            }
        }
    }
}

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The Rust sources of the workspace's crates: (crate directory name, path, text).
fn rust_sources() -> Vec<(String, PathBuf, String)> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                walk(&path, out);
            } else if path.extension().is_some_and(|e| e == "rs") {
                out.push(path);
            }
        }
    }
    let mut sources = Vec::new();
    for krate in std::fs::read_dir(workspace().join("crates")).unwrap() {
        let krate = krate.unwrap().path();
        let mut files = Vec::new();
        walk(&krate.join("src"), &mut files);
        let name = krate.file_name().unwrap().to_string_lossy().replace('-', "_");
        for file in files {
            let text = std::fs::read_to_string(&file).unwrap();
            sources.push((name.clone(), file, text));
        }
    }
    sources
}

/// Whether `path` (`a::b::c`, as a shader comment names a CPU twin) names an item of the
/// workspace: its last segment is a function, constant, type or module that exists, inside the
/// type or module the segment before it names, inside the crate its first segment names.
fn resolves(path: &str, sources: &[(String, PathBuf, String)]) -> bool {
    let segments: Vec<&str> = path.split("::").collect();
    // Library types whose methods the shaders mirror too.
    if matches!(segments[0], "f32" | "Vec3" | "glam") {
        return true;
    }
    let (krate, rest) = match segments[0] {
        "ssrao_core" | "ssrao_scene" | "ssrao_trace" | "ssrao_wgpu" => (Some(segments[0]), &segments[1..]),
        _ => (None, &segments[..]),
    };
    let in_crate: Vec<&(String, PathBuf, String)> = sources
        .iter()
        .filter(|(name, ..)| krate.is_none_or(|k| k == name))
        .collect();
    let Some((&item, scope)) = rest.split_last() else {
        return krate.is_some();
    };
    let is_type = |s: &str| s.starts_with(|c: char| c.is_ascii_uppercase()) && s.chars().any(|c| c.is_lowercase());
    let defines = |text: &str, item: &str| {
        let word = |prefix: &str| {
            text.match_indices(prefix).any(|(at, _)| {
                let after = &text[at + prefix.len()..];
                after.starts_with(item) && !after[item.len()..].starts_with(|c: char| c.is_alphanumeric() || c == '_')
            })
        };
        [
            "fn ", "const ", "static ", "struct ", "enum ", "trait ", "type ", "mod ",
        ]
        .into_iter()
        .any(word)
    };
    // A module path: a file `item.rs` or a directory `item/` under the modules of `scope`.
    let module_path = |names: &[&str]| {
        let joined = names.join("/");
        in_crate.iter().any(|(_, file, _)| {
            let file = file.to_string_lossy().replace('\\', "/");
            file.ends_with(&format!("/{joined}.rs")) || file.ends_with(&format!("/{joined}/mod.rs"))
        })
    };
    if scope.is_empty() {
        return in_crate.iter().any(|(_, _, text)| defines(text, item)) || module_path(&[item]);
    }
    let owner = scope[scope.len() - 1];
    if is_type(owner) {
        // A method or constant of a type: defined in a file with an `impl` of that type.
        in_crate.iter().any(|(_, _, text)| {
            let implements = text.lines().any(|line| {
                let line = line.trim_start();
                line.starts_with("impl")
                    && line
                        .split(|c: char| !c.is_alphanumeric() && c != '_')
                        .any(|w| w == owner)
            });
            implements && defines(text, item)
        })
    } else {
        // An item of a module (or the module itself): in a file of that module path.
        let files: Vec<&&(String, PathBuf, String)> = in_crate
            .iter()
            .filter(|(_, file, _)| {
                let file = file.to_string_lossy().replace('\\', "/");
                let joined = scope.join("/");
                file.ends_with(&format!("/{joined}.rs")) || file.contains(&format!("/{joined}/"))
            })
            .collect();
        files.iter().any(|(_, _, text)| defines(text, item)) || module_path(&[scope, &[item]].concat())
    }
}

#[test]
fn every_cpu_twin_named_in_a_shader_exists() {
    let sources = rust_sources();
    // The resolver can fail: names that do not exist are refused.
    assert!(!resolves("Frame::no_such_function", &sources));
    assert!(!resolves("ssrao_core::kernel::spec::no_such_module", &sources));
    assert!(!resolves("NoSuchType::new", &sources));
    assert!(resolves("Frame::seed_rays", &sources));
    let mut checked = 0;
    for (path, text) in wgsl_files() {
        for (number, line) in text.lines().enumerate() {
            let Some((_, comment)) = line.split_once("//") else {
                continue;
            };
            let words = comment.split(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'));
            for word in words.filter(|w| w.contains("::")) {
                let word = word.trim_matches(':');
                assert!(
                    resolves(word, &sources),
                    "{path}:{}: `{word}` names no item of the workspace",
                    number + 1
                );
                checked += 1;
            }
        }
    }
    assert!(checked > 60, "only {checked} names checked");
}
