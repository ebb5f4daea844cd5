//! The textures materials name, decoded as colour and as cut-out masks: an image embedded in a
//! binary glTF (PNG and JPEG, the formats glTF allows) and a texture file of an OBJ material
//! (PNG, JPEG, TGA, BMP), each on one textured triangle.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

fuzz_target!(init: ssrao_fuzz::init(), |data: &[u8]| {
    static FOLDER: OnceLock<tempfile::TempDir> = OnceLock::new();
    let Some((extension, image)) = ssrao_fuzz::split(data, &["png", "jpg", "tga", "bmp"]) else { return };
    if let Some(mime) = match extension {
        "png" => Some("image/png"),
        "jpg" => Some("image/jpeg"),
        _ => None,
    } {
        ssrao_fuzz::load("glb", &textured_glb(image, mime));
    }
    let folder = FOLDER.get_or_init(|| tempfile::tempdir().expect("a temporary folder")).path();
    let texture = format!("texture.{extension}");
    let files = [
        ("input.obj", "mtllib input.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nusemtl m\nf 1/1 2/2 3/3\n".into()),
        ("input.mtl", format!("newmtl m\nmap_Kd {texture}\nmap_d {texture}\n")),
    ];
    for (name, text) in files {
        std::fs::write(folder.join(name), text).expect("the input written");
    }
    std::fs::write(folder.join(&texture), image).expect("the input written");
    if let Ok(scene) = ssrao_scene::load(&folder.join("input.obj"), &ssrao_fuzz::options()) {
        ssrao_fuzz::check_scene(&scene);
    }
});

/// A binary glTF of one triangle whose material's base colour texture is `image`, alpha-masked
/// so that both the colour and the mask are made of it.
fn textured_glb(image: &[u8], mime: &str) -> Vec<u8> {
    let mut bin = Vec::new();
    for value in [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0] {
        bin.extend_from_slice(&value.to_le_bytes());
    }
    for index in [0u16, 1, 2, 0] {
        bin.extend_from_slice(&index.to_le_bytes());
    }
    bin.extend_from_slice(image);
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"TEXCOORD_0":1}},"indices":2,"material":0}}]}}],
"materials":[{{"pbrMetallicRoughness":{{"baseColorTexture":{{"index":0}}}},"alphaMode":"MASK"}}],
"textures":[{{"source":0}}],"images":[{{"bufferView":3,"mimeType":"{mime}"}}],
"buffers":[{{"byteLength":{total}}}],
"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":36}},{{"buffer":0,"byteOffset":36,"byteLength":24}},
{{"buffer":0,"byteOffset":60,"byteLength":6}},{{"buffer":0,"byteOffset":68,"byteLength":{image_length}}}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
{{"bufferView":1,"componentType":5126,"count":3,"type":"VEC2"}},
{{"bufferView":2,"componentType":5123,"count":3,"type":"SCALAR"}}]}}"#,
        total = bin.len(),
        image_length = image.len(),
    );
    let mut json = json.into_bytes();
    while json.len() % 4 != 0 {
        json.push(b' ');
    }
    let mut glb = Vec::new();
    glb.extend_from_slice(b"glTF");
    glb.extend_from_slice(&2u32.to_le_bytes());
    glb.extend_from_slice(&((12 + 8 + json.len() + 8 + bin.len()) as u32).to_le_bytes());
    glb.extend_from_slice(&(json.len() as u32).to_le_bytes());
    glb.extend_from_slice(b"JSON");
    glb.extend_from_slice(&json);
    glb.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    glb.extend_from_slice(b"BIN\0");
    glb.extend_from_slice(&bin);
    glb
}
