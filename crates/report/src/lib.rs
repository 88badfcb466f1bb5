//! Charts for vsi, drawn with `plotters` and the bundled DejaVu Sans font
//! (`fonts/DejaVuSans.ttf`, Bitstream Vera licence in `fonts/DejaVuSans-LICENSE.txt`).

pub mod acuity_plot;
pub mod psf_plot;

pub use acuity_plot::{plot_through_focus, FocusPoint};
pub use psf_plot::{plot_psf, PlotError};
