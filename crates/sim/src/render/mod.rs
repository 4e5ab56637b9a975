//! Pictures of the simulated rigs, for videos, animations and the report: one renderer for all.
//!
//! - [`scene`]: a display list in world coordinates and its two outputs, SVG
//!   ([`scene::Scene::to_svg`]) and an anti-aliased RGB raster ([`scene::Scene::to_rgb`],
//!   `tiny-skia`);
//! - [`limb`]: the towing-tank limb in side view (carriage, thigh, shank, web with its fold
//!   state, the web's force);
//! - [`quad`]: the quadruped from above and from the side (tank, path, body, limbs);
//! - [`animate`]: frames as one looping animated SVG.

pub mod animate;
pub mod limb;
pub mod quad;
pub mod scene;

pub use animate::{animated_svg, Sheet};
pub use limb::{limb_scene, LimbFrame};
pub use quad::{fitted_height, quad_scene, Projection, QuadFrame};
pub use scene::{Rgb, Scene, Shape, View};
