//! Stage 1a: a face mesh from a glTF 2.0 file (.glb, .vrm or .gltf with its buffers
//! beside it), read with the `gltf` crate through the same checks as `validate`.
//!
//! Every triangle primitive of every mesh in the default scene (or of the one node
//! `--mesh-node` names) becomes a group (named after the mesh, or `mesh N.primitive
//! M`), placed by its node's world transform. glTF vertices stay split at UV seams
//! here; [`crate::input::hm08`] welds them by position when it recognises the
//! character.

use std::path::Path;

use glam::{DMat4, DVec3};

use crate::error::{Error, Result};
use crate::input::mesh::{Group, Mesh};

/// A node of the default scene that draws a mesh, with its world transform.
#[derive(Debug, Clone)]
pub struct MeshNode {
    /// Index in `nodes`.
    pub node: usize,
    /// The node's name.
    pub name: Option<String>,
    /// Index in `meshes`.
    pub mesh: usize,
    /// The mesh's name.
    pub mesh_name: Option<String>,
    /// Node space → scene space, file units.
    pub world: DMat4,
}

impl MeshNode {
    /// `node 3 "Head" (mesh 1 "HeadMesh")`, for messages.
    pub fn describe(&self) -> String {
        let q = |n: &Option<String>| n.as_ref().map_or(String::new(), |n| format!(" `{n}`"));
        format!("node {}{} (mesh {}{})", self.node, q(&self.name), self.mesh, q(&self.mesh_name))
    }
}

/// Where a group of a mesh read by [`read`] comes from.
#[derive(Debug, Clone)]
pub struct Placement {
    /// The node drawing it.
    pub node: MeshNode,
    /// Index in the mesh's `primitives`.
    pub primitive: usize,
}

/// The nodes of the default scene (else the first) that draw a mesh, depth first
/// from the last root (the order groups are read in).
pub fn mesh_nodes(gltf: &gltf::Gltf, origin: &str) -> Result<Vec<MeshNode>> {
    let mut stack: Vec<(gltf::Node, DMat4)> = match gltf.default_scene().or_else(|| gltf.scenes().next()) {
        Some(scene) => scene.nodes().map(|n| (n, DMat4::IDENTITY)).collect(),
        None => Vec::new(),
    };
    let mut out = Vec::new();
    let mut depth = 0usize;
    while let Some((node, parent)) = stack.pop() {
        depth += 1;
        if depth > gltf.nodes().len() {
            return Err(Error::input(origin, "the node hierarchy has a cycle"));
        }
        let m = node.transform().matrix();
        let world = parent * DMat4::from_cols_array_2d(&m.map(|c| c.map(f64::from)));
        stack.extend(node.children().map(|c| (c, world)));
        if let Some(mesh) = node.mesh() {
            out.push(MeshNode {
                node: node.index(),
                name: node.name().map(str::to_string),
                mesh: mesh.index(),
                mesh_name: mesh.name().map(str::to_string),
                world,
            });
        }
    }
    Ok(out)
}

/// The one node `name` picks among `nodes`: by node name, else by mesh name; an
/// error lists them all when none or several match.
pub fn choose<'a>(nodes: &'a [MeshNode], name: &str, origin: &str) -> Result<&'a MeshNode> {
    let by_node: Vec<&MeshNode> = nodes.iter().filter(|n| n.name.as_deref() == Some(name)).collect();
    let found = if by_node.is_empty() {
        nodes.iter().filter(|n| n.mesh_name.as_deref() == Some(name)).collect()
    } else {
        by_node
    };
    let list = |nodes: &[&MeshNode]| nodes.iter().map(|n| n.describe()).collect::<Vec<_>>().join(", ");
    match found.as_slice() {
        [one] => Ok(one),
        [] => Err(Error::input(
            origin,
            format!(
                "--mesh-node `{name}`: no node or mesh of the scene has that name; the nodes that draw meshes are: {}",
                if nodes.is_empty() { "none".to_string() } else { list(&nodes.iter().collect::<Vec<_>>()) }
            ),
        )),
        several => Err(Error::input(
            origin,
            format!("--mesh-node `{name}` is ambiguous: {} match; name one node: {}", several.len(), list(several)),
        )),
    }
}

/// Loads `path`; `unit_m` is metres per file unit (glTF: 1.0).
pub fn from_gltf_file(path: &Path, unit_m: f64) -> Result<Mesh> {
    Ok(read(path, unit_m, None)?.0)
}

/// Loads `path`, only the node `node` names when given (see [`choose`]); with each
/// group's placement.
pub fn read(path: &Path, unit_m: f64, node: Option<&str>) -> Result<(Mesh, Vec<Placement>)> {
    let origin = path.display().to_string();
    let (gltf, buffers, _) = crate::input::gltf_file::open(path)?;
    let get = |b: gltf::Buffer| buffers.get(b.index()).map(|v| v.as_slice());
    let mut mesh = Mesh::empty(&origin, unit_m);
    let all = mesh_nodes(&gltf, &origin)?;
    let nodes = match node {
        Some(name) => vec![choose(&all, name, &origin)?.clone()],
        None => all,
    };
    let mut placements = Vec::new();
    let mut all_uv = true;
    for mn in nodes {
        let (world, gm) = (mn.world, gltf.meshes().nth(mn.mesh).expect("a node's mesh exists"));
        for prim in gm.primitives() {
            if prim.mode() != gltf::mesh::Mode::Triangles {
                continue;
            }
            let at = format!("meshes[{}].primitives[{}]", gm.index(), prim.index());
            let reader = prim.reader(get);
            let positions: Vec<[f32; 3]> = reader
                .read_positions()
                .ok_or_else(|| Error::input(&origin, format!("{at}: POSITION missing")))?
                .collect();
            let indices: Vec<u32> = match reader.read_indices() {
                Some(i) => i.into_u32().collect(),
                None => (0..positions.len() as u32).collect(),
            };
            if let Some(&bad) = indices.iter().find(|&&i| i as usize >= positions.len()) {
                return Err(Error::input(
                    &origin,
                    format!("{at}: index {bad} out of range ({} vertices)", positions.len()),
                ));
            }
            let uvs: Option<Vec<[f32; 2]>> =
                reader.read_tex_coords(0).map(|t| t.into_f32().map(|[u, v]| [u, 1.0 - v]).collect());
            all_uv &= uvs.as_ref().is_some_and(|u| u.len() == positions.len());
            let (vbase, fbase) = (mesh.positions.len() as u32, mesh.face_count() as u32);
            mesh.positions.extend(positions.iter().map(|p| world.transform_point3(DVec3::from(p.map(f64::from)))));
            if let Some(uvs) = uvs {
                mesh.uvs.extend(uvs);
            }
            for tri in indices.chunks_exact(3) {
                mesh.corner_vertex.extend(tri.iter().map(|&i| vbase + i));
                mesh.corner_uv.extend(tri.iter().map(|&i| vbase + i));
                mesh.face_start.push(mesh.corner_vertex.len() as u32);
            }
            let name = gm.name().map_or(format!("mesh {}.primitive {}", gm.index(), prim.index()), str::to_string);
            mesh.groups.push(Group {
                name,
                vertices: vbase..mesh.positions.len() as u32,
                faces: fbase..mesh.face_count() as u32,
            });
            placements.push(Placement { node: mn.clone(), primitive: prim.index() });
        }
    }
    if !all_uv {
        mesh.uvs.clear();
        mesh.corner_uv.clear();
    }
    mesh.check().map_err(|m| Error::input(&origin, m))?;
    Ok((mesh, placements))
}
