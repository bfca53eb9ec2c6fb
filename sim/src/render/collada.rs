//! Textured visual meshes from COLLADA (`.dae`) files, as SimplerEnv ships its Bridge toys.
//!
//! Where it sits in the data flow: when a renderer first meets a catalog object whose look
//! names a visual mesh, `geometry` reads it here into a [`TexturedMesh`] (positions with
//! texture coordinates, every node's transform applied, in the file's own frame), places it in
//! the object's frame as the collision shape is placed, and uploads it with its texture. The
//! reader covers what Blender and SimplerEnv write: `<triangles>` and `<polylist>` (fanned into
//! triangles) with `VERTEX` and `TEXCOORD` inputs, `<matrix>` node transforms, nested nodes.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use nalgebra::{Matrix4, Point3};

/// Triangles with a texture coordinate per corner.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TexturedMesh {
    /// Corner positions (m).
    pub positions: Vec<[f32; 3]>,
    /// Texture coordinates per position, image convention (v down from the top row).
    pub uvs: Vec<[f32; 2]>,
    /// Three indices per triangle.
    pub indices: Vec<u32>,
}

/// Why a COLLADA file could not be read.
#[derive(Debug, thiserror::Error)]
#[error("cannot read the visual mesh {path}: {message}")]
pub struct ColladaError {
    /// The file.
    pub path: PathBuf,
    /// What was wrong.
    pub message: String,
}

/// Reads every geometry instanced by the file's visual scene, transformed by its nodes.
pub fn load_dae(path: &Path) -> Result<TexturedMesh, ColladaError> {
    let fail = |message: String| ColladaError {
        path: path.to_path_buf(),
        message,
    };
    let text = std::fs::read_to_string(path).map_err(|e| fail(e.to_string()))?;
    let doc = roxmltree::Document::parse(&text).map_err(|e| fail(e.to_string()))?;
    let root = doc.root_element();
    let scale = child(root, "asset")
        .and_then(|a| child(a, "unit"))
        .and_then(|u| u.attribute("meter"))
        .and_then(|m| m.parse::<f32>().ok())
        .unwrap_or(1.0);
    let geometries: HashMap<&str, roxmltree::Node> = root
        .descendants()
        .filter(|n| n.has_tag_name("geometry"))
        .filter_map(|g| Some((g.attribute("id")?, g)))
        .collect();
    let mut out = TexturedMesh::default();
    let scenes = root
        .descendants()
        .filter(|n| n.has_tag_name("visual_scene"))
        .collect::<Vec<_>>();
    for scene in scenes {
        for node in scene.children().filter(|n| n.has_tag_name("node")) {
            add_node(node, &Matrix4::identity(), &geometries, &mut out).map_err(fail)?;
        }
    }
    if out.indices.is_empty() {
        return Err(fail("no triangles in the visual scene".into()));
    }
    for p in &mut out.positions {
        *p = p.map(|c| c * scale);
    }
    Ok(out)
}

fn child<'a, 'i>(n: roxmltree::Node<'a, 'i>, tag: &str) -> Option<roxmltree::Node<'a, 'i>> {
    n.children().find(|c| c.has_tag_name(tag))
}

fn numbers<T: std::str::FromStr>(n: roxmltree::Node) -> Result<Vec<T>, String> {
    n.text()
        .unwrap_or("")
        .split_ascii_whitespace()
        .map(|t| t.parse::<T>().map_err(|_| format!("`{t}` is not a number")))
        .collect()
}

fn add_node(
    node: roxmltree::Node,
    parent: &Matrix4<f64>,
    geometries: &HashMap<&str, roxmltree::Node>,
    out: &mut TexturedMesh,
) -> Result<(), String> {
    let mut m = *parent;
    for t in node.children().filter(|c| c.has_tag_name("matrix")) {
        let v: Vec<f64> = numbers(t)?;
        if v.len() != 16 {
            return Err(format!("a <matrix> has {} numbers, not 16", v.len()));
        }
        m *= Matrix4::from_row_slice(&v);
    }
    for inst in node
        .children()
        .filter(|c| c.has_tag_name("instance_geometry"))
    {
        let url = inst.attribute("url").unwrap_or("").trim_start_matches('#');
        let geometry = geometries
            .get(url)
            .ok_or_else(|| format!("no geometry `{url}`"))?;
        add_geometry(*geometry, &m, out)?;
    }
    for c in node.children().filter(|c| c.has_tag_name("node")) {
        add_node(c, &m, geometries, out)?;
    }
    Ok(())
}

/// A `<source>`'s floats, grouped by its accessor's stride.
fn source_of(mesh: roxmltree::Node, id: &str) -> Result<(Vec<f32>, usize), String> {
    let src = mesh
        .children()
        .find(|c| c.has_tag_name("source") && c.attribute("id") == Some(id))
        .ok_or_else(|| format!("no source `{id}`"))?;
    let values = numbers(child(src, "float_array").ok_or("a source without floats")?)?;
    let stride = src
        .descendants()
        .find(|c| c.has_tag_name("accessor"))
        .and_then(|a| a.attribute("stride"))
        .and_then(|s| s.parse().ok())
        .unwrap_or(3);
    Ok((values, stride))
}

fn add_geometry(
    geometry: roxmltree::Node,
    transform: &Matrix4<f64>,
    out: &mut TexturedMesh,
) -> Result<(), String> {
    let Some(mesh) = child(geometry, "mesh") else {
        return Ok(());
    };
    // <vertices id=..> names the position source that VERTEX inputs point at.
    let vertices = child(mesh, "vertices").ok_or("a mesh without <vertices>")?;
    let vertices_id = vertices.attribute("id").unwrap_or("");
    let position_src = vertices
        .children()
        .find(|c| c.has_tag_name("input") && c.attribute("semantic") == Some("POSITION"))
        .and_then(|i| i.attribute("source"))
        .ok_or("<vertices> without a POSITION input")?
        .trim_start_matches('#');
    let (positions, pstride) = source_of(mesh, position_src)?;
    for prim in mesh
        .children()
        .filter(|c| c.has_tag_name("triangles") || c.has_tag_name("polylist"))
    {
        let inputs: Vec<roxmltree::Node> = prim
            .children()
            .filter(|c| c.has_tag_name("input"))
            .collect();
        let offset_of = |semantic: &str| {
            inputs
                .iter()
                .find(|i| i.attribute("semantic") == Some(semantic))
                .map(|i| {
                    i.attribute("offset")
                        .and_then(|o| o.parse().ok())
                        .unwrap_or(0)
                })
        };
        let per_corner = inputs
            .iter()
            .filter_map(|i| i.attribute("offset")?.parse::<usize>().ok())
            .max()
            .map_or(1, |m| m + 1);
        let vertex_offset = offset_of("VERTEX").ok_or("a primitive without VERTEX input")?;
        if inputs.iter().any(|i| {
            i.attribute("semantic") == Some("VERTEX")
                && i.attribute("source").map(|s| s.trim_start_matches('#')) != Some(vertices_id)
        }) {
            return Err("a VERTEX input that does not name the mesh's <vertices>".into());
        }
        let uv = match offset_of("TEXCOORD") {
            Some(o) => {
                let id = inputs
                    .iter()
                    .find(|i| i.attribute("semantic") == Some("TEXCOORD"))
                    .and_then(|i| i.attribute("source"))
                    .unwrap_or("")
                    .trim_start_matches('#');
                Some((o, source_of(mesh, id)?))
            }
            None => None,
        };
        let p: Vec<usize> = match child(prim, "p") {
            Some(p) => numbers(p)?,
            None => continue,
        };
        // Polygons: a list of corner counts (all 3 for <triangles>).
        let corners = p.len() / per_corner;
        let counts: Vec<usize> = match child(prim, "vcount") {
            Some(v) => numbers(v)?,
            None => vec![3; corners / 3],
        };
        let mut at = 0usize;
        for n in counts {
            if n < 3 || (at + n) * per_corner > p.len() {
                return Err("a polygon with fewer than 3 corners or past the index list".into());
            }
            let corner = |k: usize| -> Result<([f32; 3], [f32; 2]), String> {
                let base = (at + k) * per_corner;
                let vi = p[base + vertex_offset];
                let pos = positions
                    .get(vi * pstride..vi * pstride + 3)
                    .ok_or_else(|| format!("position index {vi} out of range"))?;
                let w = transform.transform_point(&Point3::new(
                    pos[0] as f64,
                    pos[1] as f64,
                    pos[2] as f64,
                ));
                let t = match &uv {
                    Some((o, (values, stride))) => {
                        let ti = p[base + o];
                        let t = values
                            .get(ti * stride..ti * stride + 2)
                            .ok_or_else(|| format!("texture coordinate {ti} out of range"))?;
                        // COLLADA's v grows upward from the image's bottom row.
                        [t[0], 1.0 - t[1]]
                    }
                    None => [0.0, 0.0],
                };
                Ok(([w.x as f32, w.y as f32, w.z as f32], t))
            };
            // A fan from the first corner.
            for k in 1..n - 1 {
                for c in [0, k, k + 1] {
                    let (pos, t) = corner(c)?;
                    out.indices.push(out.positions.len() as u32);
                    out.positions.push(pos);
                    out.uvs.push(t);
                }
            }
            at += n;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const QUAD: &str = r##"<?xml version="1.0"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="centimetre" meter="0.01"/></asset>
  <library_geometries>
    <geometry id="g">
      <mesh>
        <source id="pos"><float_array id="pa" count="12">0 0 0 1 0 0 1 1 0 0 1 0</float_array>
          <technique_common><accessor source="#pa" count="4" stride="3"/></technique_common></source>
        <source id="uv"><float_array id="ua" count="8">0 0 1 0 1 1 0 1</float_array>
          <technique_common><accessor source="#ua" count="4" stride="2"/></technique_common></source>
        <vertices id="v"><input semantic="POSITION" source="#pos"/></vertices>
        <polylist count="1">
          <input semantic="VERTEX" source="#v" offset="0"/>
          <input semantic="TEXCOORD" source="#uv" offset="1" set="0"/>
          <vcount>4</vcount>
          <p>0 0 1 1 2 2 3 3</p>
        </polylist>
      </mesh>
    </geometry>
  </library_geometries>
  <library_visual_scenes>
    <visual_scene id="s">
      <node id="outer"><matrix>1 0 0 5 0 1 0 0 0 0 1 0 0 0 0 1</matrix>
        <node id="inner"><matrix>2 0 0 0 0 2 0 0 0 0 2 0 0 0 0 1</matrix>
          <instance_geometry url="#g"/></node></node>
    </visual_scene>
  </library_visual_scenes>
</COLLADA>"##;

    /// Writes `text` to its own file (tests run in parallel) and reads it.
    fn load_text(name: &str, text: &str) -> Result<TexturedMesh, ColladaError> {
        let dir = std::env::temp_dir().join(format!("sinkbench-dae-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(format!("{name}.dae"));
        std::fs::write(&path, text).unwrap();
        load_dae(&path)
    }

    #[test]
    fn a_quad_is_fanned_into_two_triangles_through_nested_transforms_and_units() {
        let m = load_text("quad", QUAD).unwrap();
        assert_eq!(m.indices.len(), 6);
        // Scaled by 2 (inner), moved 5 along x (outer), then centimetres to metres.
        let far = m.positions[2];
        assert!(
            (far[0] - 0.07).abs() < 1e-6 && (far[1] - 0.02).abs() < 1e-6,
            "{far:?}"
        );
        // Texture v flipped to the image convention.
        assert_eq!(m.uvs[0], [0.0, 1.0]);
        assert_eq!(m.uvs[2], [1.0, 0.0]);
    }

    #[test]
    fn broken_files_name_the_problem() {
        let bad_index = QUAD.replace("<p>0 0 1 1 2 2 3 3</p>", "<p>0 0 1 1 2 2 9 3</p>");
        let e = load_text("bad_index", &bad_index).unwrap_err();
        assert!(e.message.contains("position index 9"), "{e}");
        let e = load_text("empty", "<COLLADA><library_visual_scenes/></COLLADA>").unwrap_err();
        assert!(e.message.contains("no triangles"), "{e}");
        let e = load_text("truncated", "<COLLADA").unwrap_err();
        assert!(e.to_string().contains("cannot read the visual mesh"), "{e}");
    }
}
