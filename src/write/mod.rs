//! Stage 4: writers — glTF 2.0 (morph targets and animations), EXR textures, posed
//! OBJ meshes — and what they share: atomic output and the parts' colours.

pub mod atomic;
pub mod exr;
pub mod facs;
pub mod gltf;
pub mod into;
pub mod meshopt;
pub mod obj;
pub mod palette;
pub mod quantize;
pub mod vdm;
pub mod zip;
