"""Vision-simulated imaging: from measurements of one eye, the picture that person sees.

Units are in the names: `_mm`, `_um`, `_nm`, `_D` (diopters), `_m`, `_deg`, `arcmin_per_px`.
Pictures are numpy arrays: float32/float64 linear light or uint8/uint16 sRGB in, float32
linear (H, W, 3) out. Bad input raises ValueError with the message the CLI gives.
"""

from os import PathLike
from typing import Any, Literal, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

def presets() -> list[str]:
    """The names of the built-in eyes."""

_Path = Union[str, PathLike[str]]
_Ordering = Literal["ansi", "osa", "noll", "fringe", "arizona", "malacara"]
_Method = Literal["auto", "wave", "geometric"]

class Eye:
    """One eye's wave aberration: Zernike coefficients (ANSI order, um) over the pupil and at
    the wavelength of the measurement."""

    @staticmethod
    def preset(name: str) -> Eye:
        """A built-in eye (`presets()` lists them)."""
    @staticmethod
    def load(
        path: _Path,
        *,
        pupil_mm: Optional[float] = None,
        wavelength_nm: Optional[float] = None,
        ordering: _Ordering = "ansi",
    ) -> Eye:
        """A JSON or TOML eye file, or a CSV table of coefficients with its pupil_mm,
        wavelength_nm and ordering. FileNotFoundError if there is no such file."""
    @staticmethod
    def from_zernike(
        coeffs_um: Sequence[float],
        pupil_mm: float,
        wavelength_nm: float,
        ordering: _Ordering = "ansi",
        *,
        name: str = "zernike",
    ) -> Eye:
        """Coefficients listed in `ordering` from its first index (ANSI from piston j = 0;
        Noll, Fringe, Malacara from 1), converted to ANSI unit-RMS terms."""
    @staticmethod
    def fit_slopes(
        x_mm: Sequence[float],
        y_mm: Sequence[float],
        sx: Sequence[float],
        sy: Sequence[float],
        pupil_mm: float,
        order: int = 6,
        *,
        wavelength_nm: float = 555.0,
        lenslet_mm: Optional[float] = None,
        name: str = "fit",
    ) -> Eye:
        """A least-squares Zernike fit of Shack-Hartmann slopes (mrad) at lenslet centres
        (mm), as `vsi eye fit` makes it; `lenslet_mm` fits slopes averaged over each lenslet."""
    @property
    def name(self) -> str: ...
    @property
    def pupil_mm(self) -> float:
        """Pupil diameter of the measurement (mm)."""
    @property
    def wavelength_nm(self) -> float:
        """Wavelength of the measurement (nm)."""
    @property
    def coeffs_um(self) -> npt.NDArray[np.float64]:
        """ANSI coefficients from piston (j = 0), um."""
    def rescaled(self, pupil_mm: float) -> Eye:
        """The same wavefront over a smaller pupil (exact)."""
    def refraction(self, pupil_mm: Optional[float] = None) -> dict[str, Any]:
        """Sphero-cylinder from the second-order terms: M_D, J0_D, J45_D, sphere_D,
        cylinder_D (minus form), axis_deg at the measured wavelength, and `at_555nm`."""
    def rms(self, pupil_mm: Optional[float] = None, *, higher_order: bool = False) -> float:
        """RMS wavefront error (um) without piston and tilt; radial order >= 3 only with
        higher_order=True."""
    def psf(
        self,
        arcmin_per_px: float,
        size: int,
        object_D: float = 0.0,
        *,
        accommodation_D: float = 0.0,
        pupil_mm: Optional[float] = None,
        wavelength_nm: Optional[float] = None,
        method: _Method = "auto",
        rgb: bool = False,
        keep_tilt: bool = False,
        stiles_crawford: Optional[float] = None,
        rays: int = 2097152,
    ) -> npt.NDArray[np.float64]:
        """The PSF as `vsi psf` writes it to .npy: (size, size), or (size, size, 3) with
        rgb=True; odd size, row 0 at the top, summing to 1 less what falls outside."""
    def save(self, path: _Path) -> None:
        """Writes a JSON eye file."""

class Simulator:
    """One eye and its viewing settings; renders pictures, computing each depth plane's PSFs
    once for all of them."""

    def __init__(
        self,
        eye: Eye,
        *,
        pupil_mm: Optional[float] = None,
        accommodation_D: Optional[float] = None,
        fixate_m: Optional[float] = None,
        age: Optional[float] = None,
        mono: bool = False,
        wavelength_nm: Optional[float] = None,
        correct: Optional[Literal["none", "sphcyl", "rx"]] = None,
        rx: Optional[Tuple[float, float, float]] = None,
        vertex_mm: Optional[float] = None,
        add_D: Optional[float] = None,
        straylight: Union[None, Literal["none", "cie"], float] = None,
        starburst: bool = False,
        method: _Method = "auto",
        rays: int = 2097152,
        spacing_D: Optional[float] = None,
        exact: bool = False,
        edge_matting: bool = True,
        keep_tilt: bool = False,
    ) -> None:
        """Each setting as `vsi render`'s flag of that name, with the CLI's defaults."""
    def render(
        self,
        image: npt.ArrayLike,
        depth_m: Union[float, npt.ArrayLike],
        *,
        arcmin_per_px: Optional[float] = None,
        fov_deg: Optional[float] = None,
        fill_holes: bool = False,
    ) -> npt.NDArray[np.float32]:
        """What the eye sees: `image` (H, W, 3) or (H, W), float linear or uint8/uint16 sRGB;
        `depth_m` (H, W) metres or one number; float32 (H, W, 3) linear out. Releases the GIL."""
    def planes_D(self, depth_m: Union[float, npt.ArrayLike], *, fill_holes: bool = False) -> list[float]:
        """The depth planes (diopters, far to near) a render of this depth uses."""
    @property
    def psfs_computed(self) -> int:
        """PSFs computed over this simulator's life (planes x channels)."""
    @property
    def optics(self) -> dict[str, Any]:
        """The resolved optics: pupil, accommodation, wavelengths, spacing, correction."""
