"""Linear-quadratic designs: continuous LQR, LQI (integral action), sampled (ZOH) variants.

Conventions (python-control's): the law is u = -K x (LQI: u = -K [x; e] with the integrator
states e' = r - C_int x), and every design returns ``K, S, E``: gain, Riccati solution,
closed-loop eigenvalues (discrete designs: eigenvalues in the z-plane).

The integral of a rate is not controllable: with e' = r - phi' the sum e + phi is constant,
whatever u does (seed 002's wheel-speed integrator). `lqi` detects such integrators, designs
on the controllable subspace (e = -h x, the weight of e folded onto h x) and maps the gain back
with the minimum-norm split (for e = -phi: half of the phi gain on phi, minus half on e), which
is how the paper's Table 3 was computed (docs/reproduction.md, seed 002).
"""
from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np
import scipy.linalg as sla


class DesignError(ValueError):
    """A design's inputs are inconsistent (sizes, weights, sample period)."""


def _mat(name, M, shape=None) -> np.ndarray:
    M = np.atleast_2d(np.asarray(M, dtype=float))
    if shape is not None and M.shape != shape:
        raise DesignError(f"{name} must be {shape[0]}x{shape[1]}, got {M.shape[0]}x{M.shape[1]}")
    if not np.all(np.isfinite(M)):
        raise DesignError(f"{name} contains NaN or inf")
    return M


def _weights(Q, R, n, m):
    Q = _mat("Q", np.diag(Q) if np.ndim(Q) == 1 else Q)
    R = _mat("R", np.diag(R) if np.ndim(R) == 1 and np.size(R) > 1 else R)
    if Q.shape != (n, n):
        raise DesignError(f"Q must be {n}x{n} (one weight per state), got {Q.shape}")
    if R.shape != (m, m):
        raise DesignError(f"R must be {m}x{m} (one weight per input), got {R.shape}")
    return Q, R


def _system(A, B):
    A = _mat("A", A)
    n = A.shape[0]
    if A.shape != (n, n):
        raise DesignError(f"A must be square, got {A.shape}")
    B = _mat("B", B)
    if B.shape[0] != n:
        B = B.T if B.shape[1] == n else B
    if B.shape[0] != n:
        raise DesignError(f"B must have {n} rows (one per state), got {B.shape}")
    return A, B


# -- continuous ---------------------------------------------------------------------------
def lqr(A, B, Q, R):
    """Continuous LQR: K, S, E = lqr(A, B, Q, R) for u = -K x (python-control's ct.lqr).

    Q, R may be matrices or 1-D arrays of diagonal weights.
    """
    A, B = _system(A, B)
    Q, R = _weights(Q, R, A.shape[0], B.shape[1])
    K, S, E = ct.lqr(A, B, Q, R)
    return np.asarray(K), np.asarray(S), np.asarray(E)


def augment(A, B, C_int):
    """The integrator-augmented plant of LQI: x_e = [x; e], e' = r - C_int x (seed 002 eq. 23)."""
    A, B = _system(A, B)
    C = _mat("C_int", C_int)
    n, m, k = A.shape[0], B.shape[1], C.shape[0]
    if C.shape[1] != n:
        raise DesignError(f"C_int must have {n} columns (one per state), got {C.shape}")
    Ae = np.block([[A, np.zeros((n, k))], [-C, np.zeros((k, k))]])
    Be = np.vstack([B, np.zeros((k, m))])
    return Ae, Be


@dataclass(frozen=True)
class Reduction:
    """x_e = T z: the controllable subspace of the augmented plant, coordinates z.

    `rate_integrators` lists the integrators (0-based, among C_int's rows) that integrate a
    rate and are therefore dropped: on the subspace e_i = -h_i x.
    """

    T: np.ndarray
    rate_integrators: tuple[int, ...]

    def gain_to_full(self, Kz):
        """Minimum-norm K with K T = Kz (the equal split between phi and e)."""
        T = self.T
        return Kz @ np.linalg.solve(T.T @ T, T.T)


def reduction(A, B, C_int, tol=1e-9) -> Reduction:
    """Find the integrators of a rate: rows c of C_int with c = h A and h B = 0 for some h.

    Then d/dt (e + h x) = -c x + h (A x + B u) = 0: the mode e + h x is stuck at s = 0.
    """
    A, B = _system(A, B)
    C = _mat("C_int", C_int)
    n, k = A.shape[0], C.shape[0]
    keep_e, hs = [], {}
    M = np.hstack([A, B])  # h [A B] = [c 0]
    for i in range(k):
        target = np.concatenate([C[i], np.zeros(B.shape[1])])
        h, *_ = np.linalg.lstsq(M.T, target, rcond=None)
        if np.linalg.norm(M.T @ h - target) <= tol * max(1.0, np.linalg.norm(target)):
            hs[i] = h
        else:
            keep_e.append(i)
    T = np.zeros((n + k, n + len(keep_e)))
    T[:n, :n] = np.eye(n)
    for i, h in hs.items():
        T[n + i, :n] = -h
    for j, i in enumerate(keep_e):
        T[n + i, n + j] = 1.0
    return Reduction(T, tuple(sorted(hs)))


def _reduced_plant(A, B, C_int):
    Ae, Be = augment(A, B, C_int)
    red = reduction(A, B, C_int)
    T = red.T
    Tp = np.linalg.pinv(T)
    # T spans an invariant subspace of Ae containing range(Be): z' = Tp Ae T z + Tp Be u.
    return Ae, Be, red, Tp @ Ae @ T, Tp @ Be


def lqi(A, B, C_int, Q, R, sample_period=None):
    """LQ with integral action on the outputs C_int x: K, S, E for u = -K [x; e].

    Q weighs x_e = [x; e] ((n+k)x(n+k) or n+k diagonal weights), R the inputs. Integrators
    of a rate (uncontrollable mode at s = 0) are handled as described in the module doc; then
    S is the Riccati solution on the controllable subspace and E its closed-loop eigenvalues
    (the stuck mode, at s = 0 whatever K, is left out). With `sample_period`, the design is
    the discrete one on the zero-order-hold discretisation (see `dlqr`) of the augmented plant,
    i.e. e is integrated exactly over the period; a sampled law that updates e by forward
    Euler differs from that by O(T).
    """
    A, B = _system(A, B)
    Ae, Be, red, Az, Bz = _reduced_plant(A, B, C_int)
    Q, R = _weights(Q, R, Ae.shape[0], B.shape[1])
    Qz = red.T.T @ Q @ red.T
    if sample_period is None:
        Kz, S, E = lqr(Az, Bz, Qz, R)
    else:
        Kz, S, E = dlqr(Az, Bz, Qz, R, sample_period)
    return red.gain_to_full(Kz), S, E


# -- sampled (zero-order hold) --------------------------------------------------------------
def _period(T):
    T = float(T)
    if not np.isfinite(T) or T <= 0:
        raise DesignError(f"sample period must be a positive number of seconds, got {T}")
    return T


def zoh(A, B, T):
    """Exact zero-order-hold discretisation: (Ad, Bd) for x[k+1] = Ad x[k] + Bd u[k]."""
    A, B = _system(A, B)
    T = _period(T)
    n, m = B.shape
    E = sla.expm(np.block([[A, B], [np.zeros((m, n + m))]]) * T)
    return E[:n, :n], E[:n, n:]


def sampled_cost(A, B, Q, R, T):
    """The continuous cost integrated over one ZOH period: (Qd, Rd, Nd) (Van Loan).

    sum_k [x' Qd x + 2 x' Nd u + u' Rd u] equals int (x'Qx + u'Ru) dt exactly for a held u,
    so the discrete design tends to the continuous one as T -> 0.
    """
    A, B = _system(A, B)
    n, m = B.shape
    Q, R = _weights(Q, R, n, m)
    T = _period(T)
    F = np.block([[A, B], [np.zeros((m, n + m))]])
    W = sla.block_diag(Q, R)
    big = np.block([[-F.T, W], [np.zeros_like(F), F]]) * T
    Ebig = sla.expm(big)
    Phi = Ebig[n + m:, n + m:]
    Wd = Phi.T @ Ebig[:n + m, n + m:]
    Wd = 0.5 * (Wd + Wd.T)
    return Wd[:n, :n], Wd[n:, n:], Wd[:n, n:]


def dlqr(A, B, Q, R, T):
    """Discrete LQR for the continuous plant (A, B) sampled through a ZOH at period T.

    The weights are the continuous Q, R integrated over the period (`sampled_cost`), so the
    gain K (u[k] = -K x[k]) minimises the same continuous cost under the hold. E are the
    closed-loop eigenvalues in the z-plane.
    """
    A, B = _system(A, B)
    Ad, Bd = zoh(A, B, T)
    Qd, Rd, Nd = sampled_cost(A, B, Q, R, T)
    K, S, E = ct.dlqr(Ad, Bd, Qd, Rd, Nd)
    return np.asarray(K), np.asarray(S), np.asarray(E)


def sampled_spectral_radius(A, B, K, T, C_int=None, delay=False) -> float:
    """Spectral radius of x[k+1] = (Ad - Bd K) x[k]: a continuous gain applied through a ZOH.

    With integrator states (K has n + k columns), pass `C_int`: the integrators are integrated
    exactly over the period with the plant, and a rate integrator's stuck mode (at z = 1
    whatever K) is left out. The loop is stable if the result is < 1.

    `delay=True` is the loop as a Jacobi master runs it (fmpy, libcosim, Ecos): the law's
    output over [t_k, t_k+1) was read before the plant's states of t_k reached it, so it
    acts on x[k-1] (its integrators, advanced in its own step, are those of t_k):
    u[k] = -Kx x[k-1] - Ke e[k].
    """
    A, B = _system(A, B)
    n, m = B.shape
    K = _mat("K", K)
    if K.shape[0] != m and K.shape[1] == m:
        K = K.T
    if C_int is None:
        if K.shape != (m, n):
            raise DesignError(f"K must be {m}x{n} for this plant, got {K.shape} "
                              "(pass C_int for a gain with integrator states)")
        Ad, Bd = zoh(A, B, T)
        if delay:
            return _radius(np.block([[Ad, -Bd @ K], [np.eye(n), np.zeros((n, n))]]))
        return float(max(abs(np.linalg.eigvals(Ad - Bd @ K))))
    Ae, Be, red, Az, Bz = _reduced_plant(A, B, C_int)
    if K.shape != (m, Ae.shape[0]):
        raise DesignError(f"K must be {m}x{Ae.shape[0]} (states and integrators), got {K.shape}")
    Ad, Bd = zoh(Az, Bz, T)
    if delay:
        full = red.T                          # [x; e] = full @ z
        Kx, Ke = K[:, :n] @ full[:n], K[:, n:] @ full[n:]
        nz = Ad.shape[0]
        return _radius(np.block([[Ad - Bd @ Ke, -Bd @ Kx], [np.eye(nz), np.zeros((nz, nz))]]))
    return float(max(abs(np.linalg.eigvals(Ad - Bd @ (K @ red.T)))))


def _radius(Phi) -> float:
    return float(max(abs(np.linalg.eigvals(Phi))))
