"""SpotFi smoothing and 2-D MUSIC over angle and time of flight, batched over links.

SpotFi (Kotaru et al., SIGCOMM 2015): the M x K CSI of one packet is rearranged into a matrix
whose columns are the (ma antennas x mk subcarriers) sub-arrays at every shift, so coherent
multipath (the same packet over several paths) no longer collapses the covariance rank. MUSIC
(Schmidt 1986) then scans P(s, tau) = 1 / ||E_n^H a(s, tau)||^2 with the steering vector

    a(s, tau) = u(s) (x) v(tau),   u_a = exp(-j 2 pi (d/lambda) a s),   v_k = exp(-j 2 pi k df tau),

s = sin(theta) the direction cosine along the array axis. ||E_n^H a||^2 = ||a||^2 - ||E_s^H a||^2
with the few signal eigenvectors E_s, which is cheaper to evaluate.

Cost (``python bench/csi_cost.py``): everything is batched over the links of a step. The
smoothed matrices are one strided copy of a sliding-window view; the covariances are one
batched GEMM of the small Hermitian form X X^H (30 x 30, not X^H X, 96 x 96) in the CSI's
precision (complex64 from the profile); the top eigenvector comes from batched power iteration
that drops each link from the batch once it has converged, and the eigendecompositions of more
paths (or of the few links that do not converge) run as one ``np.linalg.eigh`` over a stacked
(links, m, m) array.
"""

from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view


def smooth(csi: np.ndarray, ma: int, mk: int) -> np.ndarray:
    """SpotFi's smoothed CSI matrix.

    Args:
        csi: (L, P, M, K) complex CSI of P packets, M antennas, K subcarriers.
        ma: antennas per sub-array.
        mk: subcarriers per sub-array.

    Returns:
        (L, ma mk, P (M - ma + 1)(K - mk + 1)) complex; row a mk + k, column (packet, shifts).
    """
    nl, p, m, k = csi.shape
    win = sliding_window_view(csi, (ma, mk), axis=(2, 3))  # (L, P, Sa, Sk, ma, mk), a view (no copy)
    return np.ascontiguousarray(win.transpose(0, 4, 5, 1, 2, 3)).reshape(nl, ma * mk, -1)


def signal_subspace(x: np.ndarray, weights: np.ndarray | None, paths: int, power_iterations: int = 30,
                    tol: float = 1e-5) -> np.ndarray:
    """(L, m, paths) orthonormal signal eigenvectors of the covariance of x (L, m, C), columns weighted (L, C)
    (None: all 1; a column of zeros is a weight 0).

    The covariance R = X W X^H is the small (m x m) Hermitian form (m = 30 rows against C = 96
    columns for SpotFi's defaults), one batched GEMM in x's precision (complex64 from the CSI
    profile), left unnormalised (eigenvectors do not depend on scale). Then one batched
    ``np.linalg.eigh``; for a single path the top eigenvector comes from batched power iteration
    instead (the same vector up to phase; tests compare the two), started from the covariance's
    strongest column and run on each link until its iterate turns by less than ``tol`` [rad] per
    iteration (at most ``power_iterations``, then ``eigh`` for the links still turning).
    """
    xw = x if weights is None else x * weights.astype(x.real.dtype)[:, None, :]
    r = xw @ np.swapaxes(np.conj(x), 1, 2)  # (L, m, m), one batched GEMM
    if paths == 1 and power_iterations > 0:
        return _top_eigenvector(r, power_iterations, tol)
    _, vec = np.linalg.eigh(r)  # ascending eigenvalues, one batched call
    return vec[:, :, -paths:]


def _unit(v: np.ndarray) -> np.ndarray:
    """v (L, m, 1) scaled to unit norm per link."""
    return v / np.maximum(np.sqrt((v.real ** 2 + v.imag ** 2).sum(axis=1, keepdims=True)), np.finfo(v.real.dtype).tiny)


def _top_eigenvector(r: np.ndarray, iterations: int, tol: float, block: int = 4) -> np.ndarray:
    """(L, m, 1) top eigenvector of each Hermitian r (L, m, m) by power iteration, in blocks of
    ``block`` iterations; a link leaves the batch once its last iterate turned by < tol [rad]
    (the angle between successive unit iterates after aligning their phase). The few links still
    turning after ``iterations`` (second eigenvalue close to the first) get ``np.linalg.eigh``."""
    col = np.argmax((np.abs(r) ** 2).sum(axis=1), axis=1)  # (L,)
    v = _unit(r[np.arange(r.shape[0]), :, col][:, :, None])  # (L, m, 1)
    out = v.copy()
    active = np.arange(r.shape[0])
    done = 0
    while done < iterations and active.size:
        for _ in range(min(block, iterations - done)):
            prev, v = v, _unit(r @ v)
        done += block
        out[active] = v
        c = np.sum(np.conj(prev) * v, axis=1, keepdims=True)  # (La, 1, 1)
        turn = np.linalg.norm(v - prev * (c / np.maximum(np.abs(c), np.finfo(c.real.dtype).tiny)), axis=(1, 2))
        keep = turn >= tol
        if not keep.all():
            active, r, v = active[keep], r[keep], v[keep]
    if active.size:  # not converged within the cap (lambda_2 close to lambda_1): the exact vector
        out[active] = np.linalg.eigh(r)[1][:, :, -1:]
    return out


def music_spectrum(es: np.ndarray, ma: int, mk: int, spacing: float, df_hz: float, sin_grid: np.ndarray,
                   tof_grid_s: np.ndarray) -> np.ndarray:
    """MUSIC pseudo-spectrum 1 / ||E_n^H a||^2 on a grid.

    With g_a(tau) = sum_k conj(E_s[a, k]) v_k(tau) per signal eigenvector,
    ||E_s^H a||^2 = sum_{a, b} M_ab(tau) u_a(s) conj(u_b(s)), M_ab = sum_p g_a conj(g_b), and
    u_a conj(u_b) depends only on the lag b - a: the (S, T) scan costs one multiply-add per lag.

    Args:
        es: (L, ma mk, paths) signal eigenvectors.
        ma, mk: sub-array antennas and subcarriers.
        spacing: antenna spacing [wavelengths].
        df_hz: spacing of the reported subcarriers [Hz].
        sin_grid: (S,) direction cosines s = sin(theta) scanned.
        tof_grid_s: (T,) times of flight scanned [s].

    Returns:
        (L, S, T) pseudo-spectrum.
    """
    nl, m, p = es.shape
    v = np.exp(-2j * np.pi * df_hz * np.arange(mk)[:, None] * tof_grid_s[None, :])  # (mk, T)
    e4 = np.conj(np.moveaxis(es.reshape(nl, ma, mk, p), 3, 1))  # (L, P, ma, mk)
    g = e4 @ v  # (L, P, ma, T)
    q = np.zeros((nl, sin_grid.size, tof_grid_s.size))
    q += (np.abs(g) ** 2).sum(axis=(1, 2))[:, None, :]  # lag 0
    for lag in range(1, ma):
        d = (g[:, :, :-lag] * np.conj(g[:, :, lag:])).sum(axis=(1, 2))  # (L, T) sum_a M_{a, a+lag}
        w = np.exp(2j * np.pi * spacing * lag * sin_grid)  # (S,) u_a conj(u_{a+lag}) = e^{+j 2 pi d lag s}
        q += 2 * (d.real[:, None, :] * w.real[None, :, None] - d.imag[:, None, :] * w.imag[None, :, None])
    return 1.0 / np.maximum(m - q, 1e-9)


def two_antenna_peak(es: np.ndarray, mk: int, spacing: float, df_hz: float, tof_grid_s: np.ndarray) -> np.ndarray:
    """Direction cosine (L,) of the highest MUSIC peak for 2-antenna sub-arrays, exact in angle.

    With ma = 2 the scan is ||E_s^H a||^2 = A(tau) + 2 Re(B(tau) e^{j 2 pi d s}) with
    A = sum_p |g_0|^2 + |g_1|^2 and B = sum_p g_0 conj(g_1): for each tau it is largest at
    s = -arg(B) / (2 pi d) (|s| <= 1 when d <= 1/2), where it equals A + 2 |B|. A 1-D scan over
    tau then gives the global peak without an angle grid (the same peak the 2-D scan finds).
    """
    nl, m, p = es.shape
    v = np.exp(-2j * np.pi * df_hz * np.arange(mk)[:, None] * tof_grid_s[None, :])  # (mk, T)
    g = np.conj(np.moveaxis(es.reshape(nl, 2, mk, p), 3, 1)) @ v  # (L, P, 2, T)
    big_a = (np.abs(g) ** 2).sum(axis=(1, 2))  # (L, T)
    big_b = (g[:, :, 0] * np.conj(g[:, :, 1])).sum(axis=1)  # (L, T)
    best = np.argmax(big_a + 2 * np.abs(big_b), axis=1)  # (L,)
    s = -np.angle(big_b[np.arange(nl), best]) / (2 * np.pi * spacing)
    return np.clip(s, -1.0, 1.0)


def pick_direct_path(spec: np.ndarray, peaks: int, within_db: float = 0.01) -> tuple[np.ndarray, np.ndarray]:
    """The direct path of each link: among the ``peaks`` highest local maxima that are at most
    ``within_db`` below the highest, the one with the smallest time of flight (SpotFi: the
    direct path arrives first).

    Args:
        spec: (L, S, T) pseudo-spectrum (angle axis S, time-of-flight axis T).
        peaks: local maxima considered.
        within_db: how far below the highest peak a candidate may be [dB].

    Returns:
        angle index (L,) float (refined by a parabola through the log-spectrum), ToF index (L,) int.
    """
    nl, s, t = spec.shape
    pad = np.pad(np.log(spec), ((0, 0), (1, 1), (1, 1)), constant_values=-np.inf)
    core = pad[:, 1:-1, 1:-1]
    is_max = np.ones(core.shape, dtype=bool)
    for da in (-1, 0, 1):
        for dt in (-1, 0, 1):
            if da or dt:
                is_max &= core >= pad[:, 1 + da:1 + da + s, 1 + dt:1 + dt + t]
    score = np.where(is_max, core, -np.inf).reshape(nl, s * t)
    k = min(peaks, s * t)
    top = np.argpartition(-score, k - 1, axis=1)[:, :k]  # (L, k) flat indices
    val = np.take_along_axis(score, top, axis=1)  # (L, k) natural-log spectrum
    ok = np.isfinite(val) & (val >= val.max(axis=1, keepdims=True) - within_db * np.log(10) / 10)
    tof_idx = np.where(ok, top % t, t + 1)
    best = np.take_along_axis(top, np.argmin(tof_idx, axis=1)[:, None], axis=1)[:, 0]  # (L,)
    ia, it = best // t, best % t
    lo, hi = np.clip(ia - 1, 0, s - 1), np.clip(ia + 1, 0, s - 1)
    rows = np.arange(nl)
    y0, y1, y2 = core[rows, lo, it], core[rows, ia, it], core[rows, hi, it]
    den = y0 - 2 * y1 + y2
    with np.errstate(invalid="ignore", divide="ignore"):
        shift = np.where((lo < ia) & (ia < hi) & (den < 0), 0.5 * (y0 - y2) / den, 0.0)
    return ia + np.clip(np.nan_to_num(shift), -0.5, 0.5), it
