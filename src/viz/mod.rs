//! Drawing for people to look at: boxes, cylinders and labels over camera images, laid out
//! as one contact sheet of all cameras.
pub mod bev_plot;
pub mod calibration_sheet;
pub mod contact_sheet;
pub mod fonts;
pub mod overlay;
pub mod palette;
pub mod text;

pub use contact_sheet::{contact_sheet, Tile};
pub use overlay::{cylinder_outline, LabeledBox, Polyline};
pub use palette::id_colour;
pub use text::{draw_label, draw_text, label_height, text_width};
