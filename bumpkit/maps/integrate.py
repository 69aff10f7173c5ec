"""Normal maps back to height maps: least-squares integration of the slope field.

A normal map only stores slopes, so the height comes back up to a constant (the
result has mean zero) and in texel units unless a physical scale is given.

``method="fft"`` (tileable maps)
    Solves min |D_x h - g_x|^2 + |D_y h - g_y|^2 over periodic h in the Fourier
    domain, with D the transfer function of the *same* kernel that made the map
    (central differences by default: D_x = i sin w_x). For a map made by
    :func:`bumpkit.maps.normalmap.height_to_normal` with ``edge="wrap"`` this inverts it
    exactly, except for the frequencies that kernel cannot see (for central
    differences, the Nyquist rows and columns), which come back as zero.
``method="lsq"`` (free edges)
    Least squares against central differences with clamped edges (the operator
    ``height_to_normal(kernel="central", edge="clamp")`` applies). Started from the
    exact solution of a nearby problem, the Neumann Poisson equation on the grid's
    edges (slope between neighbours = mean of their two slopes), solved with a
    DCT-II (Simchony, Chellappa and Shao, 1990), then refined by conjugate gradients
    on the normal equations (the DCT start alone is a degree or so off on real maps;
    the README's Accuracy section gives the figures).
"""

from __future__ import annotations

import numpy as np

from .. import _native
from ..conventions import DEFAULT_CONVENTION, GREEN_SIGN
from ..errors import InputError
from .normalmap import DEFAULT_KERNEL, KERNELS, SMOOTHING, decode_normals, slope_scale

METHODS = ("fft", "lsq")
DEFAULT_METHOD = "fft"
#: Steepest slope accepted (|n_z| floor): normals at or past the horizon would give
#: infinite slopes; 0.01 is a tilt of 89.4 degrees.
MIN_NZ = 0.01
#: Conjugate-gradient steps after the DCT start of ``method="lsq"``.
LSQ_ITERATIONS = 60


def normal_slopes(normals, *, convention: str = DEFAULT_CONVENTION) -> tuple[np.ndarray, np.ndarray]:
    """Per-texel height derivatives ``(d/dcolumn, d/drow)`` encoded by a normal map.

    ``normals``: (H, W, 3) float unit vectors, or an encoded uint8/uint16/float image
    (decoded with :func:`bumpkit.maps.normalmap.decode_normals`). Returns two (H, W) float64.
    """
    if convention not in GREEN_SIGN:
        raise InputError(f"convention={convention!r}: expected one of {', '.join(GREEN_SIGN)}")
    n = np.asarray(normals)
    if n.ndim != 3 or n.shape[2] not in (3, 4):
        raise InputError(f"normals of shape {n.shape}: expected (H, W, 3)")
    if n.dtype.kind in "ui":
        n = decode_normals(n)
    n = n[:, :, :3].astype(np.float64)
    if not np.isfinite(n).all():
        raise InputError("normals contain NaN or Inf")
    nz = np.maximum(n[:, :, 2], MIN_NZ)
    return -n[:, :, 0] / nz, GREEN_SIGN[convention] * n[:, :, 1] / nz


def normal_to_height(normals, *, convention: str = DEFAULT_CONVENTION, method: str = DEFAULT_METHOD,
                     kernel: str = DEFAULT_KERNEL, height_range: float = 1.0,
                     texel_size: float | None = None, texture_size: float | None = None,
                     strength: float = 1.0, iterations: int = LSQ_ITERATIONS) -> np.ndarray:
    """Integrate a normal map to a height map.

    Parameters
    ----------
    normals
        ``(H, W, 3)`` float unit normals or an encoded ``(H, W, 3|4)`` normal map.
    convention
        Green channel convention of ``normals``.
    method
        ``"fft"`` (periodic) or ``"lsq"`` (free edges); see the module notes.
    kernel
        For ``"fft"``: the kernel the map was made with (its transfer function is
        inverted). Ignored by ``"lsq"``.
    height_range, texel_size, texture_size, strength
        The physical scale the map was made with (see
        :func:`bumpkit.maps.normalmap.slope_scale`); the default returns texel units.
    iterations
        Most conjugate-gradient steps for ``"lsq"`` (0: the DCT start only).

    Returns
    -------
    numpy.ndarray
        ``(H, W)`` float32 height with mean zero such that
        ``height_to_normal(h, same scale and kernel)`` reproduces ``normals``.
    """
    if method not in METHODS:
        raise InputError(f"method={method!r}: expected one of {', '.join(METHODS)}")
    if kernel not in KERNELS:
        raise InputError(f"kernel={kernel!r}: expected one of {', '.join(KERNELS)}")
    gx, gy = normal_slopes(normals, convention=convention)
    W = gx.shape[1]
    scale = slope_scale(W, height_range=height_range, texel_size=texel_size,
                        texture_size=texture_size, strength=strength)
    if scale == 0:
        raise InputError("the slope scale (strength * height_range / texel_size) is zero")
    h = _integrate_fft(gx, gy, kernel) if method == "fft" else _integrate_lsq(gx, gy, iterations)
    h /= scale
    h -= h.mean()
    return h.astype(np.float32)


def kernel_transfer(kernel: str, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Fourier transfer functions (D_x, D_y) of a derivative kernel on an (H, W) torus.

    Shapes (1, W//2+1) / (H, 1) broadcastable to the rfft2 grid, as complex arrays.
    """
    H, W = shape
    wx = 2 * np.pi * np.fft.rfftfreq(W)[None, :]
    wy = 2 * np.pi * np.fft.fftfreq(H)[:, None]
    if kernel == "spectral":
        dx = 1j * wx
        dy = 1j * wy
        if W % 2 == 0:
            dx[:, -1] = 0
        if H % 2 == 0:
            dy[H // 2, :] = 0
        return dx + 0 * wy, dy + 0 * wx
    if kernel == "central4":
        return 1j * (8 * np.sin(wx) - np.sin(2 * wx)) / 6 + 0 * wy, 1j * (8 * np.sin(wy) - np.sin(2 * wy)) / 6 + 0 * wx
    a, b = SMOOTHING[kernel]
    return 1j * np.sin(wx) * (b + 2 * a * np.cos(wy)), 1j * np.sin(wy) * (b + 2 * a * np.cos(wx))


def _integrate_fft(gx: np.ndarray, gy: np.ndarray, kernel: str) -> np.ndarray:
    from scipy import fft

    workers = _native.threads()  # this process's share of the CPUs, as the C kernels use

    dx, dy = kernel_transfer(kernel, gx.shape)
    Gx = fft.rfft2(gx, workers=workers)
    Gy = fft.rfft2(gy, workers=workers)
    denom = (dx * dx.conj() + dy * dy.conj()).real
    num = dx.conj() * Gx + dy.conj() * Gy
    # Frequencies the kernel does not see (its null space, and the mean) are set to 0.
    seen = denom > 1e-12
    Hf = np.where(seen, num / np.where(seen, denom, 1.0), 0)
    return fft.irfft2(Hf, s=gx.shape, workers=workers)


def _integrate_lsq(gx: np.ndarray, gy: np.ndarray, iterations: int) -> np.ndarray:
    from scipy.sparse.linalg import LinearOperator, cg

    h0 = _poisson_neumann(gx, gy)
    if iterations <= 0 or gx.size < 2:
        return h0
    H, W = gx.shape

    def normal_matrix(v):
        ax, ay = _central_clamped(v.reshape(H, W))
        return _central_clamped_adjoint(ax, ay).ravel()

    op = LinearOperator((H * W, H * W), matvec=normal_matrix, dtype=np.float64)
    h, _info = cg(op, _central_clamped_adjoint(gx, gy).ravel(), x0=h0.ravel(),
                  maxiter=int(iterations), rtol=1e-7)
    return h.reshape(H, W)


def _central_clamped(h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    p = np.pad(h, 1, mode="edge")
    return 0.5 * (p[1:-1, 2:] - p[1:-1, :-2]), 0.5 * (p[2:, 1:-1] - p[:-2, 1:-1])


def _central_clamped_adjoint(ax: np.ndarray, ay: np.ndarray) -> np.ndarray:
    """Transpose of :func:`_central_clamped` (its index maps j+1 -> min(j+1, W-1) etc.)."""
    out = np.zeros(ax.shape)
    out[:, 1:] += 0.5 * ax[:, :-1]
    out[:, -1] += 0.5 * ax[:, -1]
    out[:, :-1] -= 0.5 * ax[:, 1:]
    out[:, 0] -= 0.5 * ax[:, 0]
    out[1:, :] += 0.5 * ay[:-1, :]
    out[-1, :] += 0.5 * ay[-1, :]
    out[:-1, :] -= 0.5 * ay[1:, :]
    out[0, :] -= 0.5 * ay[0, :]
    return out


def _poisson_neumann(gx: np.ndarray, gy: np.ndarray) -> np.ndarray:
    from scipy import fft

    workers = _native.threads()  # this process's share of the CPUs, as the C kernels use

    H, W = gx.shape
    # Slope across each edge between neighbours: mean of the two texels' estimates.
    px = 0.5 * (gx[:, 1:] + gx[:, :-1])  # (H, W-1)
    py = 0.5 * (gy[1:, :] + gy[:-1, :])  # (H-1, W)
    div = np.zeros((H, W))
    div[:, :-1] += px
    div[:, 1:] -= px
    div[:-1, :] += py
    div[1:, :] -= py
    # Normal equations: -L h = div with L the Neumann graph Laplacian, diagonal in DCT-II.
    D = fft.dctn(div, type=2, norm="ortho", workers=workers)
    lx = 2 - 2 * np.cos(np.pi * np.arange(W) / W)
    ly = 2 - 2 * np.cos(np.pi * np.arange(H) / H)
    lam = ly[:, None] + lx[None, :]
    lam[0, 0] = 1.0
    Hd = -D / lam
    Hd[0, 0] = 0.0
    return fft.idctn(Hd, type=2, norm="ortho", workers=workers)
