//! Triangle meshes from Wavefront OBJ files: `v x y z` vertices and `f` faces (polygons are
//! split into fans; `i/t/n` index forms and negative indices are accepted), everything
//! else ignored.

use std::path::Path;

use crate::error::Error;

/// A triangle mesh as read: vertices and 0-based triangle indices.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ObjMesh {
    /// Vertex positions.
    pub vertices: Vec<[f64; 3]>,
    /// Triangles (right-hand order as in the file).
    pub triangles: Vec<[u32; 3]>,
}

/// Reads an OBJ file.
pub fn read_obj(path: &Path) -> Result<ObjMesh, Error> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::file(path, e))?;
    parse_obj(&text).map_err(|(line, reason)| Error::Mesh {
        path: path.to_path_buf(),
        line,
        reason,
    })
}

/// Parses OBJ text; an error is `(line, reason)`.
pub fn parse_obj(text: &str) -> Result<ObjMesh, (usize, String)> {
    let mut mesh = ObjMesh::default();
    for (k, line) in text.lines().enumerate() {
        let number = k + 1;
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => {
                let mut p = [0.0; 3];
                for c in &mut p {
                    *c = words
                        .next()
                        .and_then(|w| w.parse::<f64>().ok())
                        .filter(|v| v.is_finite())
                        .ok_or((number, "a vertex needs three finite coordinates".to_owned()))?;
                }
                mesh.vertices.push(p);
            }
            Some("f") => {
                let n = mesh.vertices.len() as i64;
                let corners = words
                    .map(|w| {
                        let i: i64 = w
                            .split('/')
                            .next()
                            .and_then(|s| s.parse().ok())
                            .ok_or((number, format!("bad face index `{w}`")))?;
                        let i = if i < 0 { n + i } else { i - 1 };
                        if (0..n).contains(&i) {
                            Ok(i as u32)
                        } else {
                            Err((
                                number,
                                format!("face index `{w}` names no vertex read so far"),
                            ))
                        }
                    })
                    .collect::<Result<Vec<u32>, _>>()?;
                if corners.len() < 3 {
                    return Err((number, "a face needs at least three vertices".to_owned()));
                }
                for w in 1..corners.len() - 1 {
                    mesh.triangles
                        .push([corners[0], corners[w], corners[w + 1]]);
                }
            }
            _ => {}
        }
    }
    if mesh.triangles.is_empty() {
        return Err((0, "no faces".to_owned()));
    }
    Ok(mesh)
}
