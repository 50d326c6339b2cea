"""The frames of the blade and the one rotation between them (the paper's Fig. 1, ``shared/notes``).

- ground X (down), Y (lateral, horizontal), Z (downwind, along the shaft of an aligned rotor);
- rotating x (radial), y (in the plane of rotation, the direction of blade motion), z = Z, at azimuth psi = Omega t
  (psi = 0 with the blade pointing down, x = X): x = cos(psi) X + sin(psi) Y, y = -sin(psi) X + cos(psi) Y;
- blade e_x (undeformed elastic axis, preconed by beta_p toward +z), e_y = y, e_z (flap direction):
  e_x = cos(bp) x + sin(bp) z, e_z = -sin(bp) x + cos(bp) z.

The functions take the cosines and sines of psi and beta_p (cp, sp, cb, sb) and work on scalars and arrays alike.
"""

from __future__ import annotations

from .jit import kernel

__all__ = ["ground_to_blade", "blade_to_ground", "position"]


@kernel
def ground_to_blade(X, Y, Z, cp, sp, cb, sb):
    """Components (e_x, e_y, e_z) of the ground-frame vector (X, Y, Z)."""
    ex = X * cp * cb + Y * sp * cb + Z * sb
    ey = -X * sp + Y * cp
    ez = -X * cp * sb - Y * sp * sb + Z * cb
    return ex, ey, ez


@kernel
def blade_to_ground(ex, ey, ez, cp, sp, cb, sb):
    """Components (X, Y, Z) of the blade-frame vector (e_x, e_y, e_z): the transpose of ``ground_to_blade``."""
    X = ex * cp * cb - ey * sp - ez * cp * sb
    Y = ex * sp * cb + ey * cp - ez * sp * sb
    Z = ex * sb + ez * cb
    return X, Y, Z


@kernel
def position(x, v, w, cp, sp, cb, sb, e1):
    """Ground-frame position (X, Y, Z) of the point at x along the undeformed elastic axis deflected by v (along
    e_y) and w (along e_z), the hub centre at the origin and the root at e1 along the rotating x."""
    X, Y, Z = blade_to_ground(x, v, w, cp, sp, cb, sb)
    return X + e1 * cp, Y + e1 * sp, Z
