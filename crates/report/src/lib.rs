//! Charts for vsi, drawn with `plotters` and the bundled DejaVu Sans font
//! (`fonts/DejaVuSans.ttf`, Bitstream Vera licence in `fonts/DejaVuSans-LICENSE.txt`).

pub mod focus_plot;
pub mod html;
pub mod psf_plot;

pub use focus_plot::plot_through_focus;
pub use psf_plot::{plot_psf, PlotError};
