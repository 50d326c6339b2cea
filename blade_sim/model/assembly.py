"""The assembly of the modal matrices and the aerodynamic quadrature of one blade: the kernel data.

Every structural term of ``blade_sim.model.kernel``'s list (S1-S3, I1-I2, G1, H1, D1, C1-C2) is an exact integral
on the modal grid, precomputed here once; the aerodynamic terms are evaluated at the spanwise Gauss points of the
blade's stations at every call, from the shapes and section data stored here, but for the pitch-rate model's
apparent mass (A4), whose five coefficients in theta_GS are stored (``Mq``, from ``kernel.apparent_mass``). All
arrays float64, normalized by M_b Omega^2 l^2 (forces) as the equations.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..modes import centrifugal_tension

__all__ = ["KernelData", "assemble"]


class KernelData(NamedTuple):
    """What the compiled kernel reads: scalars of the model and the precomputed arrays (N modes per DOF, P
    aerodynamic points; forces normalized by M_b Omega^2 l^2; shapes d/dx in 1/m)."""

    n_modes: int            # N
    length: float           # l, m
    Omega: float            # rad/s
    precone: float          # beta_p, rad
    rho: float              # air density, kg/m^3
    lift_slope: float       # a, 1/rad
    Cd0: float              # profile drag
    force_scale: float      # M_b Omega^2 l^2, N m: the normalization of every generalized force
    hub_height: float       # H, m
    taylor: bool            # the paper's Taylor form of the shear law (else the power law)
    shadow_amplitude: float  # A of Eq. 35
    shadow_half_width: float  # psi_w, rad
    gravity: float          # g / (Omega^2 l), 0 without gravity
    aero: bool              # aerodynamic loads on
    pitch_rate: bool        # the pitch-rate and apparent-mass aerodynamics (A3, A4; beyond the paper)
    M_b: float              # blade mass, kg
    hub_offset: float       # e1, m
    root_EI_flap: float     # root section: EI3, EI2, GJ (N m^2), built-in twist (rad), x_II (m)
    root_EI_lag: float
    root_GJ: float
    root_twist: float
    root_x_II: float
    root_tension: float     # centrifugal tension at the root, N
    Minv: np.ndarray        # (3N,) inverse modal masses
    Mq: np.ndarray          # (5,3N,3N) mass matrix M_bar + M_a(theta_GS) = Mq[0] + cos Mq[1] + sin Mq[2] + cos 2 Mq[3]
    #                         + sin 2 Mq[4] (of theta_GS); M_a (A4) zero without the pitch-rate model
    K0: np.ndarray          # (3N,3N) stiffness at theta_GS = 0 (S1 + S2 + S3 at zero pitch)
    Kc: np.ndarray          # (3N,3N) parts of S2 + S3 multiplying cos 2theta_GS - 1
    Ks: np.ndarray          # (3N,3N) ... and sin 2theta_GS
    Fc: np.ndarray          # (3N,) S3 forcing multiplying cos 2theta_GS
    Fs: np.ndarray          # (3N,) ... and sin 2theta_GS
    F0: np.ndarray          # (3N,) constant forcing (I2)
    G: np.ndarray           # (3N,3N) gyroscopic (I1) plus structural damping (D1), force = -G x'
    Fay: np.ndarray         # (3N,) forcing of a unit field acceleration (per mass / (Omega^2 l)) along e_y
    Faz: np.ndarray         # (3N,) the same along e_z
    KT: np.ndarray          # (3N,3N) tension stiffness for a unit axial field acceleration
    Ccor: np.ndarray        # (3N,3N,3N) quadratic Coriolis tensor: F_i += sum_jk Ccor[i,j,k] x_j x'_k
    xa: np.ndarray          # (P,) aerodynamic points x, m
    wa: np.ndarray          # (P,) their quadrature weights, m
    ra: np.ndarray          # (P,) r = e1 + x cos bp
    ba: np.ndarray          # (P,) semichord
    tw: np.ndarray          # (P,) built-in twist, its sine and cosine
    stw: np.ndarray
    ctw: np.ndarray
    xA: np.ndarray          # (P,) aerodynamic-centre offset
    eta: np.ndarray         # (N,P) flap shapes and d/dx
    deta: np.ndarray
    gam: np.ndarray         # (N,P) lag shapes and d/dx
    dgam: np.ndarray
    phs: np.ndarray         # (N,P) torsion shapes
    gust: np.ndarray        # (n_g, 6): amplitude, frequency, phase, direction X, Y, Z
    ma: np.ndarray          # (P,) mass per length (root loads)
    kma: np.ndarray         # (P,) k_m^2
    kka: np.ndarray         # (P,) k_m2^2 - k_m1^2
    Wm0: np.ndarray         # (P,) int_x^l m ds, kg
    Wm1: np.ndarray         # (P,) int_x^l m s ds, kg m
    d2eta0: np.ndarray      # (N,) root curvatures (1/m^2) of the flap and lag shapes and torsion slope (1/m)
    d2gam0: np.ndarray
    dphs0: np.ndarray


def assemble(blade, options, turbine, modes, precone: float, hub_height: float) -> KernelData:
    """The kernel data of a blade (its x_A and precone already applied) with its rotating modes."""
    N = int(options.n_modes)
    beta = precone
    Om = turbine.Omega
    l = blade.length
    Mb = turbine.M_b
    D = Mb * Om**2 * l**2  # normalization of every generalized force
    cb, sb = math.cos(beta), math.sin(beta)
    g = modes.grid
    X = g.x
    W = g.weights * l  # quadrature weights in metres
    P = g.props
    m = P["mass"]
    sl = slice(0, N)
    eta, deta, d2eta = modes.flap.shapes[sl], modes.flap.d1[sl] / l, modes.flap.d2[sl] / l**2
    gam, dgam, d2gam = modes.lag.shapes[sl], modes.lag.d1[sl] / l, modes.lag.d2[sl] / l**2
    phs = modes.torsion.shapes[sl]
    kk = P["k_m"] ** 2 - 2.0 * P["k_m1"] ** 2  # k_m2^2 - k_m1^2
    n3 = 3 * N
    G_, H_, F_ = slice(0, N), slice(N, 2 * N), slice(2 * N, 3 * N)

    def integ(*fs):
        out = W.copy()
        for f in fs:
            out = out * f
        return out.sum(axis=-1)

    def outer(a_, b_, c):
        return np.einsum("p,ip,jp->ij", W * c, a_, b_)

    # mass
    Mg = outer(eta, eta, m) / Mb
    Mh = outer(gam, gam, m) / Mb
    Mf = outer(phs, phs, m * P["k_m"] ** 2) / (Mb * l**2)
    Mdiag = np.concatenate([np.diag(Mg), np.diag(Mh), np.diag(Mf)])
    # S1: the modes' stiffness (elastic + centrifugal + propeller at theta = 0)
    wbar = np.concatenate([modes.flap.frequencies[sl], modes.lag.frequencies[sl], modes.torsion.frequencies[sl]]) / Om
    K1 = np.diag(Mdiag * wbar**2)

    # S2 + S3: theta = theta_GS + theta0(x); for each of the three coefficient patterns (constant, c2S = cos
    # 2theta_GS, s2S = sin 2theta_GS) the stiffness difference to the modes' operator:
    #   sin^2 theta      = 1/2 - c2S cos(2 theta0)/2 + s2S sin(2 theta0)/2
    #   sin theta cos th = c2S sin(2 theta0)/2 + s2S cos(2 theta0)/2
    #   cos 2theta - 1   = -1 + c2S cos(2 theta0) - s2S sin(2 theta0)
    # so K(theta_GS) = Kconst + c2S Kc2 + s2S Ks2, and the propeller forcing -1/2 prop sin 2theta likewise.
    t0 = P["twist"]
    dEI = P["EI_lag"] - P["EI_flap"]  # EI2 - EI3
    prop = m * kk * (Om * cb) ** 2

    def twist_stiffness(ss, sc_, pc):
        """Stiffness difference to the modes' operator for sin^2(theta) = ss, sin(theta) cos(theta) = sc_ and
        cos(2 theta) - 1 = pc (arrays over the grid): S2 in bending, S3 in torsion."""
        K = np.zeros((n3, n3))
        K[G_, G_] = l**2 * outer(d2eta, d2eta, dEI * ss) / D
        K[H_, H_] = -l**2 * outer(d2gam, d2gam, dEI * ss) / D
        Kgh = -l**2 * outer(d2eta, d2gam, dEI * sc_) / D
        K[G_, H_] = Kgh
        K[H_, G_] = Kgh.T
        K[F_, F_] = outer(phs, phs, prop * pc) / D
        return K

    c2t0, s2t0 = np.cos(2 * t0), np.sin(2 * t0)
    one = np.ones_like(t0)
    Kconst = twist_stiffness(0.5 * one, 0.0 * one, -one)
    Kc2 = twist_stiffness(-0.5 * c2t0, 0.5 * s2t0, c2t0)
    Ks2 = twist_stiffness(0.5 * s2t0, 0.5 * c2t0, -s2t0)
    Fc = np.zeros(n3)
    Fs = np.zeros(n3)
    Fc[F_] = -0.5 * integ(prop * s2t0, phs) / D
    Fs[F_] = -0.5 * integ(prop * c2t0, phs) / D
    K0 = K1 + Kconst + Kc2  # at theta_GS = 0; the kernel adds (c2S - 1) Kc2 + s2S Ks2

    # I1 gyroscopic (force = -G x') and D1 structural damping
    Gm = np.zeros((n3, n3))
    Ggh = 2.0 * sb * outer(eta, gam, m) / Mb  # F_g += +2 sb int m eta gamma h'
    Gm[G_, H_] = -Ggh
    Gm[H_, G_] = Ggh.T  # F_h += -2 sb int m gamma eta g'
    zeta = np.repeat(np.asarray(options.damping, dtype=float), N)
    Gm += np.diag(2.0 * zeta * wbar * Mdiag)
    # I2 precone centrifugal relief
    F0 = np.zeros(n3)
    F0[G_] = -sb * integ(m * (blade.hub_offset + X * cb), eta) / (Mb * l)
    # G1/H1: unit normalized field acceleration (a / (Omega^2 l)) along e_y and e_z, and axial (tension)
    Fay = np.zeros(n3)
    Fay[H_] = -integ(m, gam) / Mb  # p_y = m a_y -> F_h = -l int p_y gamma / D
    Faz = np.zeros(n3)
    Faz[G_] = integ(m, eta) / Mb  # p_z = m a_z -> F_g = l int p_z eta / D
    Mcum = _cumulative_from_tip(X, W, m)  # int_x^l m ds at the grid points, kg
    KT = np.zeros((n3, n3))
    KT[G_, G_] = l * l * outer(deta, deta, Mcum) / (Mb * l)
    KT[H_, H_] = l * l * outer(dgam, dgam, Mcum) / (Mb * l)
    # C1 + C2: Coriolis of foreshortening and of the axial force; Gam_k(x) = int_x^l m gamma_k ds
    Gam = np.array([_cumulative_from_tip(X, W, m * gam[k]) for k in range(N)])
    C = np.zeros((n3, n3, n3))
    fac = 2.0 * cb * l / Mb
    A_ = np.einsum("p,ip,jp,kp->ijk", W, Gam, dgam, dgam)  # int Gam_i gamma_j' gamma_k'
    B_ = np.einsum("p,ip,jp,kp->ijk", W, Gam, deta, deta)  # int Gam_i eta_j' eta_k'
    # C1 (lag load): F_h_i -= fac [A_ijk h_j h'_k + B_ijk g_j g'_k]
    C[H_, H_, H_] -= fac * A_
    C[H_, G_, G_] -= fac * B_
    # C2 (tension): F_g_i += fac int Gam_k eta_j' eta_i' g_j h'_k ; F_h_i += fac int Gam_k gamma_j' gamma_i' h_j h'_k
    C[G_, G_, H_] += fac * np.einsum("p,kp,jp,ip->ijk", W, Gam, deta, deta)
    C[H_, H_, H_] += fac * np.einsum("p,kp,jp,ip->ijk", W, Gam, dgam, dgam)

    # aerodynamic grid and the root-load data there
    xa, wa = blade.quadrature(options.n_aero)
    pa = blade.at(xa)
    xb = xa / l

    def ev(dof, k):  # shapes at the aerodynamic points, d^k/dx^k
        return modes.evaluate(dof, xb, k)[sl] / l**k

    gust = np.array([[gu.amplitude, gu.frequency, gu.phase, *gu.direction] for gu in options.gusts],
                    dtype=float).reshape(-1, 6)

    def mass(s):
        return np.interp(s, blade.r, blade.mass)

    T0 = centrifugal_tension(blade, Om, beta, np.zeros(1))[0]
    Mq = np.zeros((5, n3, n3))
    Mq[0] = np.diag(Mdiag)
    arrays = dict(
        Minv=1.0 / Mdiag, Mq=Mq, K0=K0, Kc=Kc2, Ks=Ks2, Fc=Fc, Fs=Fs, F0=F0, G=Gm, Fay=Fay, Faz=Faz, KT=KT, Ccor=C,
        xa=xa, wa=wa, ra=blade.hub_offset + xa * cb, ba=0.5 * pa["chord"], tw=pa["twist"], stw=np.sin(pa["twist"]),
        ctw=np.cos(pa["twist"]), xA=pa["x_A"], eta=ev("flap", 0), deta=ev("flap", 1), gam=ev("lag", 0),
        dgam=ev("lag", 1), phs=ev("torsion", 0), gust=gust, ma=pa["mass"], kma=pa["k_m"] ** 2,
        kka=pa["k_m"] ** 2 - 2 * pa["k_m1"] ** 2, Wm0=_span_integral_from(blade, xa, mass),
        Wm1=_span_integral_from(blade, xa, lambda s: mass(s) * s),
        d2eta0=modes.evaluate("flap", [0.0], 2)[sl, 0] / l**2, d2gam0=modes.evaluate("lag", [0.0], 2)[sl, 0] / l**2,
        dphs0=modes.evaluate("torsion", [0.0], 1)[sl, 0] / l)
    kd = KernelData(
        n_modes=N, length=float(l), Omega=float(Om), precone=float(beta), rho=float(turbine.rho),
        lift_slope=float(turbine.lift_slope), Cd0=float(turbine.Cd0), force_scale=float(D),
        hub_height=float(hub_height), taylor=options.shear_form == "taylor",
        shadow_amplitude=float(options.shadow_amplitude), shadow_half_width=float(options.shadow_half_width),
        gravity=float(turbine.g / (Om**2 * l)) if options.gravity else 0.0, aero=bool(options.aero),
        pitch_rate=bool(options.pitch_rate_terms and options.aero), M_b=float(Mb),
        hub_offset=float(blade.hub_offset), root_EI_flap=float(blade.EI_flap[0]), root_EI_lag=float(blade.EI_lag[0]),
        root_GJ=float(blade.GJ[0]), root_twist=float(blade.twist[0]), root_x_II=float(blade.x_II[0]),
        root_tension=float(T0), **{k: np.ascontiguousarray(v, dtype=float) for k, v in arrays.items()})
    if kd.pitch_rate:
        kd = kd._replace(Mq=_apparent_mass_coefficients(kd))
    return kd


def _apparent_mass_coefficients(kd: KernelData) -> np.ndarray:
    """Mq of the kernel data: M_bar + M_a(theta_GS) as the five coefficients of its trigonometric polynomial of
    degree 2 in theta_GS (``kernel.apparent_mass``: the section loads are linear in sin, cos of theta_GS + theta0,
    their projections on the bending DOFs quadratic), from M_a at five equally spaced pitches (exact: the
    discrete Fourier transform of a degree-2 polynomial on five points has no aliasing)."""
    from .jit import plain
    from .kernel import apparent_mass

    am = plain(apparent_mass)
    t = 2.0 * math.pi * np.arange(5) / 5.0
    Ms = np.array([am(float(tk), kd) for tk in t])
    out = np.empty_like(kd.Mq)
    out[0] = kd.Mq[0] + Ms.mean(axis=0)
    for i, f in enumerate((np.cos(t), np.sin(t), np.cos(2 * t), np.sin(2 * t))):
        out[i + 1] = 0.4 * np.einsum("k,kij->ij", f, Ms)
    return np.ascontiguousarray(out)


def _span_integral_from(blade, x: np.ndarray, f) -> np.ndarray:
    """int_x^l f(s) ds for a function f (of an array) smooth within each station interval: 8-point Gauss on the
    part of x's interval beyond x, plus the whole intervals beyond it (summed once from the tip)."""
    gx, gw = np.polynomial.legendre.leggauss(8)
    r = blade.r
    a, b = r[:-1], r[1:]

    def gauss(lo, hi):
        s = lo[:, None] + 0.5 * (hi - lo)[:, None] * (gx + 1)
        return 0.5 * (hi - lo) * (f(s.ravel()).reshape(s.shape) @ gw)

    tail = np.concatenate([np.cumsum(gauss(a, b)[::-1])[::-1], [0.0]])  # tail[k] = int_{r_k}^l
    x = np.asarray(x, dtype=float)
    k = np.clip(np.searchsorted(r, x, side="right") - 1, 0, len(a) - 1)  # the interval holding x
    lo = np.minimum(np.maximum(x, a[k]), b[k])
    return gauss(lo, b[k]) + tail[k + 1]


def _cumulative_from_tip(x: np.ndarray, w: np.ndarray, f: np.ndarray) -> np.ndarray:
    """int_x^l f ds at the Gauss points x of the modal grid (weights w), by the composite rule.

    The modal grid has 5 Gauss points per element; within an element the partial integral from a point to the
    element end is done with the element's Lagrange interpolant of f through its 5 points (exact for degree 4).
    """
    npts = len(x)
    k = 5
    ne = npts // k
    xg = np.polynomial.legendre.leggauss(k)[0]
    xg = 0.5 * (xg + 1.0)  # local nodes on [0, 1]
    # weights of int_{xi_a}^{1} l_b(xi) dxi for Lagrange basis l_b at the nodes
    V = np.vander(xg, k, increasing=True)  # V[a, p] = xi_a^p
    coef = np.linalg.inv(V)  # l_b(xi) = sum_p coef[p, b] xi^p
    p = np.arange(k)
    Ipart = (1.0 - xg[:, None] ** (p[None, :] + 1)) / (p[None, :] + 1)  # int_{xi_a}^1 xi^p
    Wpart = Ipart @ coef  # (a, b)
    fe = f.reshape(ne, k)
    he = w.reshape(ne, k).sum(axis=1)  # element lengths (weights sum to h)
    elem_int = (w.reshape(ne, k) * fe).sum(axis=1)
    tail = np.concatenate([np.cumsum(elem_int[::-1])[::-1][1:], [0.0]])  # integral over the elements after e
    return (he[:, None] * (fe @ Wpart.T) + tail[:, None]).ravel()
