//! Charts for vsi, drawn with `plotters` and the bundled DejaVu Sans font
//! (`fonts/DejaVuSans.ttf`, Bitstream Vera licence in `fonts/DejaVuSans-LICENSE.txt`).

pub mod acuity_plot;
pub mod focus_plot;
pub mod html;
pub mod psf_plot;

pub use acuity_plot::{plot_acuity_through_focus, FocusPoint};
pub use focus_plot::plot_through_focus;
pub use psf_plot::{plot_psf, PlotError};
