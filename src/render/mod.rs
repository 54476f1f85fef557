//! Small, self-contained software rasterizer for face previews.
//!
//! * [`draw`] renders a [`RenderMesh`] into an [`Image`] with a z-buffer,
//!   per-pixel interpolated normals, a key/fill/ambient/specular lighting rig,
//!   2×2 supersampling and gamma-correct (linear → sRGB) output; eyes
//!   ([`Iris`]) get a round iris and pupil per pixel.
//! * [`Camera::framing`] builds an orthographic camera that frames a bounding
//!   box for a [`View`].
//! * [`Image`] is a plain 8-bit RGB buffer with PNG output, blitting and a
//!   built-in bitmap font ([`Image::draw_text`]).
//! * [`contact_sheet`] lays out labelled tiles in a grid.
//! * [`from_gltf::BlendFace`] poses a mesh by blending morph targets (a baked
//!   file as engines receive it); [`clip`] writes clip previews (APNG, strips).
//!
//! Scene conventions: +Y is up, the face looks towards +Z and the character's
//! left is +X. In [`View::Front`] the camera looks from +Z towards -Z, so +X
//! appears on the right of the image.
//!
//! Everything is safe, single-threaded Rust; distinct images can be rendered
//! in parallel by the caller.

pub mod clip;
mod face;
mod font;
pub mod from_gltf;
mod image;
mod iris;
pub mod ortho;
mod raster;
mod sheet;

pub use crate::render::face::{FacePreview, Framing};
pub use crate::render::font::{text_width, ADVANCE, GLYPH_HEIGHT, GLYPH_WIDTH, LINE_HEIGHT};
pub use crate::render::image::Image;
pub use crate::render::iris::{Eyeball, Iris};
pub(crate) use crate::render::raster::linear_to_srgb;
pub use crate::render::raster::{draw, Camera, Painted, RenderMesh, View};
pub use crate::render::sheet::contact_sheet;
