//! Writer: a posed mesh as Wavefront OBJ (opens in MeshLab, Blender, trimesh), with
//! the input's groups, faces and UVs, in metres.

use std::io::Write;
use std::path::Path;

use glam::DVec3;

use crate::error::Result;
use crate::input::mesh::Mesh;
use crate::write::atomic;

/// Writes `mesh` with vertices at `positions` (mesh units) to `path`, scaled to metres.
pub fn write(path: &Path, mesh: &Mesh, positions: &[DVec3], comment: &str) -> Result<()> {
    atomic::write_file(path, |w| write_to(w, mesh, positions, comment))
}

/// Writes the OBJ text to `w`.
pub fn write_to(w: &mut dyn Write, mesh: &Mesh, positions: &[DVec3], comment: &str) -> std::io::Result<()> {
    for line in comment.lines() {
        writeln!(w, "# {line}")?;
    }
    writeln!(w, "# units: metres; +Y up, +Z front, +X character's left")?;
    for p in positions {
        let m = *p * mesh.unit_m;
        writeln!(w, "v {} {} {}", m.x as f32, m.y as f32, m.z as f32)?;
    }
    for t in &mesh.uvs {
        writeln!(w, "vt {} {}", t[0], t[1])?;
    }
    for g in &mesh.groups {
        writeln!(w, "o {}", g.name)?;
        for f in g.faces.start as usize..g.faces.end as usize {
            let (a, b) = (mesh.face_start[f] as usize, mesh.face_start[f + 1] as usize);
            write!(w, "f")?;
            for c in a..b {
                match mesh.corner_uv.get(c) {
                    Some(t) => write!(w, " {}/{}", mesh.corner_vertex[c] + 1, t + 1)?,
                    None => write!(w, " {}", mesh.corner_vertex[c] + 1)?,
                }
            }
            writeln!(w)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn written_obj_reloads_with_the_same_topology() {
        let mesh = Mesh::builtin_head();
        let mut buf = Vec::new();
        write_to(&mut buf, &mesh, &mesh.positions, "test").unwrap();
        let back = Mesh::from_obj_text(std::str::from_utf8(&buf).unwrap(), "back.obj", 1.0).unwrap();
        assert_eq!(back.positions.len(), mesh.positions.len());
        assert_eq!(back.corner_vertex, mesh.corner_vertex);
        assert_eq!(back.corner_uv, mesh.corner_uv);
        for (a, b) in back.positions.iter().zip(&mesh.positions) {
            assert!((*a - *b * 0.1).length() < 1e-6);
        }
    }
}
