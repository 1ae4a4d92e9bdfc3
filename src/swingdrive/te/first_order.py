"""First-order TE models: ``paper`` (Wei 2020, eqs (1)-(27) as printed) and ``linear`` (consistent signs).

Both models say that each tooth's TE is a linear combination of the component errors, with
coefficients fixed by the ideal mesh state (:mod:`swingdrive.kinematics`). This module computes
those coefficients once per design and angle grid; evaluating an error set, or thousands of them
in a Monte Carlo, is then a matrix product.

``linear`` linearises the two contact conditions of tooth ``j`` about the ideal drive
(MODEL.md sect. 6). The roller stays on the wave generator: along ``n_H``

    O2U dbeta = (Rot(phi) e_H) . n_H + w_H(psi) - dO2 . n_H - dl (e_rod . n_H)

(``dO1/dbeta = J (O1 - O2)`` has the component ``O2U`` along ``n_H``), and on the ring: along ``n_K``

    OT deta = O2V dbeta + dO2 . n_K + dl (e_rod . n_K) - (Rot(eta) e_K) . n_K + w_K

(the ring turned by ``deta`` moves its contact point by ``deta J N``, of normal component ``OT``).
``w_K`` is the ring material added along the normal: the form error ``e_delta``, the radial error
``R_k (e_r . n_K)`` (Wei 2020, eq. (13)) and the pitch error, a rotation of space ``k`` by
``-s P_k / rho_p`` which gives ``TE = P_k / rho_p`` exactly (``rho_p``: :attr:`Design.pitch_radius`).
The TE of the tooth is ``s deta`` (positive = output leads, MODEL.md sect. 2).

``paper`` follows Wei 2020, eqs (1)-(27): every error projected on ``MO1`` or ``O1N``, the projections added
(Wei 2020, eqs (3), (8), (12), (15), (18)), converted with the unsigned distances:
``TE = (dE_H + dE_BH) |O2V| / (|O2U| |OT|) + (dE_BK + dE_K) / |OT|`` (Wei 2020, eqs (25)-(27) with Wei 2020, eq. (24)).
Read literally, Wei 2020, eq. (5) turns the swing-rod eccentricity with the WG angle ``delta`` and Wei 2020, eq. (10)
swaps sine and cosine and turns it with the ring angle ``eta``; both are implemented as printed.
Comparing the two models shows where the printed superposition is wrong: the rod terms enter Wei 2020, eq. (25)
with the sign of the WG terms, where the contact condition above gives them the opposite sign, and
the unsigned distances cannot give the change of sign between lift and return flanks.

Near the dwell points ``u = 0, pi`` the moment arm ``OT`` vanishes and both models diverge like
``1/OT``: points with ``|OT|`` below :data:`DWELL_FRACTION` of its maximum are masked
(``valid = False``, coefficient 0), never returned as huge numbers.
"""

from __future__ import annotations

import collections
import functools
import hashlib
import threading
from dataclasses import dataclass

import numpy as np

from swingdrive.constants import FIRST_ORDER_MODELS
from swingdrive.geometry import dot, rotate, unit
from swingdrive.kinematics import MeshState, mesh_state
from swingdrive.te.errors import ErrorSet
from swingdrive.te.layout import BLOCKS, ERROR_FIELDS, field_rule, layout_of

DWELL_FRACTION = 0.15  # |OT| / max|OT| below which a tooth is "at a dwell": there 1/OT amplifies any
# error more than ~7x its mid-stroke value, and the first-order models stop being meaningful.

MODELS_FIRST_ORDER = FIRST_ORDER_MODELS


def ring_space(design, phase, teeth):
    """Index ``k`` of the ring tooth space that tooth ``j`` touches at unwrapped phase ``u``.

    The ring frame position of tooth ``j`` is ``Rot(2 pi j / Zk) P(u)`` and
    ``P(u + 2 pi n) = Rot(-s 2 pi n / Zk) P(u)``, so it lies in space ``(j - s n) mod Zk`` with
    ``n = floor(u / 2 pi)``. Space boundaries are ring tooth tips (the dwell ``u = 0``).
    """
    n = np.floor(phase / (2.0 * np.pi)).astype(int)
    return np.mod(np.asarray(teeth)[None, :] - design.direction * n, design.ring_teeth)


def valid_mask(design, state: MeshState):
    """True where the first-order models are valid (``|OT|`` above :data:`DWELL_FRACTION` of its max)."""
    ot_max = _ot_max(design)
    return np.abs(state.OT) >= DWELL_FRACTION * ot_max


@functools.lru_cache(maxsize=64)  # a Design is frozen and hashable; every model call asks again
def _ot_max(design) -> float:
    phi = np.linspace(0.0, 2.0 * np.pi / design.waves, 721)
    return float(np.abs(mesh_state(design, phi, [0]).OT).max())


@dataclass(frozen=True)
class Coefficients:
    """Per-tooth first-order coefficients [rad per mm], arrays of shape ``(n_phi, n_teeth, ...)``.

    ``TE_j = wg_ecc . e_H + wg_profile * w_H(psi) + rod_ecc . dO2_j + rod_length * dl_j
    + ring_ecc . e_K + ring_form * e_delta + ring_radial * R_k + ring_pitch * P_k``
    with ``k = space``; zero where ``valid`` is False.
    """

    model: str
    state: MeshState
    valid: np.ndarray
    psi: np.ndarray  # WG body angle of the contact point M [rad]
    space: np.ndarray  # ring space index in contact
    wg_ecc: np.ndarray
    wg_profile: np.ndarray
    rod_ecc: np.ndarray
    rod_length: np.ndarray
    ring_ecc: np.ndarray
    ring_form: np.ndarray
    ring_radial: np.ndarray
    ring_pitch: np.ndarray

    def evaluate(self, errors: ErrorSet) -> np.ndarray:
        """Per-tooth TE [rad], shape ``(n_phi, n_teeth)``, 0 at masked points."""
        t = self.state.teeth
        at = {"one": lambda v: v, "rods": lambda v: v[t][None, ...], "spaces": lambda v: v[self.space],
              "psi": lambda v: v(self.psi)}  # each error's value at tooth j, ring space k, WG body angle psi
        te = None
        for name in ERROR_FIELDS:  # the field's coefficient times its value (Coefficients docstring)
            rule, vector = field_rule(name)
            c, v = getattr(self, name), at[rule](getattr(errors, name))
            term = dot(c, v) if vector else c * v
            te = term if te is None else te + term
        return np.where(self.valid, te, 0.0)

    def matrix(self, design, wg_orders=()) -> np.ndarray:
        """Dense per-tooth influence tensor ``(n_phi, n_teeth, n_params)`` in the order of
        :func:`swingdrive.te.errors.parameter_names` (:class:`~swingdrive.te.layout.ParameterLayout`)."""
        n_phi, n_t = self.valid.shape
        lay = layout_of(design, wg_orders)
        out = np.zeros((n_phi, n_t, lay.count))
        tcols, teeth = np.arange(n_t), self.state.teeth
        ii, jj = np.meshgrid(np.arange(n_phi), tcols, indexing="ij")
        for b in BLOCKS:
            c, cols = getattr(self, b.field), lay.columns(b.name)
            if b.size == "one":  # every tooth sees the one value
                out[..., cols[0]] = c
            elif b.size == "rods" and b.vector:  # tooth j sees its own rod's error
                for comp in range(2):
                    out[:, tcols, cols[teeth, comp]] = c[..., comp]
            elif b.size == "rods":
                out[:, tcols, cols[teeth]] = c
            elif b.size == "spaces":  # tooth j sees the error of the ring space it touches
                np.add.at(out, (ii, jj, cols[self.space]), c)
            else:  # WG harmonic order n: w_H(psi) = c_n cos(n psi) + s_n sin(n psi)
                for i, order in enumerate(lay.wg_orders):
                    out[..., cols[i, 0]] = c * np.cos(order * self.psi)
                    out[..., cols[i, 1]] = c * np.sin(order * self.psi)
        return out * self.valid[..., None]


_COEFFICIENT_CACHE: collections.OrderedDict = collections.OrderedDict()
_COEFFICIENT_CACHE_SIZE = 8  # (design, grid) pairs kept: the per-group TE curves of one drive ask 7 times for the same
_COEFFICIENT_LOCK = threading.Lock()


def first_order_coefficients(design, wg_angle, teeth=None, model: str = "linear", mask: bool = True) -> Coefficients:
    """Influence coefficients of every component error on each tooth's TE.

    They depend on the design and the grid only, not on the errors: the last few are kept (keyed on
    the design, the model and the grid's bytes) and returned again, read-only, so that the TE of each
    error group of one drive costs one evaluation, not one solve of the mesh each.

    Parameters
    ----------
    design : Design
    wg_angle : array_like
        WG angles ``phi`` [rad].
    teeth : array_like of int, optional
        Teeth to evaluate (default all).
    model : {"linear", "paper"}
    mask : bool
        Apply the dwell mask (default). ``False`` keeps every point with a non-zero ``OT`` (the
        coefficients grow like ``1/OT`` there; times ``OT`` they give the finite gap of the loaded
        drive, :mod:`swingdrive.load.solver`).

    Returns
    -------
    Coefficients
    """
    if model not in MODELS_FIRST_ORDER:
        raise ValueError(f"model={model!r}: first-order models are {', '.join(MODELS_FIRST_ORDER)}")
    phi_key = np.ascontiguousarray(wg_angle, dtype=float)
    teeth_key = None if teeth is None else np.ascontiguousarray(teeth).tobytes()
    key = (design, model, bool(mask), phi_key.shape, hashlib.sha1(phi_key.tobytes()).digest(), teeth_key)
    with _COEFFICIENT_LOCK:
        hit = _COEFFICIENT_CACHE.get(key)
        if hit is not None:
            _COEFFICIENT_CACHE.move_to_end(key)
            return hit
    out = _coefficients(design, wg_angle, teeth, model, mask)
    for v in vars(out).values():
        if isinstance(v, np.ndarray):
            v.flags.writeable = False
    with _COEFFICIENT_LOCK:
        _COEFFICIENT_CACHE[key] = out
        while len(_COEFFICIENT_CACHE) > _COEFFICIENT_CACHE_SIZE:
            _COEFFICIENT_CACHE.popitem(last=False)
    return out


def _coefficients(design, wg_angle, teeth, model, mask) -> Coefficients:
    st = mesh_state(design, wg_angle, teeth)
    s = design.direction
    phi = st.wg_angle[:, None]
    eta = phi / design.signed_ratio  # nominal ring angle [rad]
    valid = valid_mask(design, st) if mask else np.abs(st.OT) > 1e-9
    with np.errstate(divide="ignore", invalid="ignore"):
        if model == "linear":
            a = np.where(valid, st.O2V / (st.OT * st.O2U), 0.0)  # WG-side errors: dbeta / i_K per mm
            c = np.where(valid, 1.0 / st.OT, 0.0)  # ring-side errors
            rod_sign = -1.0
        else:
            a = np.where(valid, np.abs(st.O2V) / (np.abs(st.OT) * np.abs(st.O2U)), 0.0)
            c = np.where(valid, 1.0 / np.abs(st.OT), 0.0)
            rod_sign = 1.0
    e_rod = unit(st.O1 - st.O2)
    n_h_body = rotate(st.n_H, -phi)  # n_H seen in the WG body frame
    n_k_body = rotate(st.n_K, -eta)  # n_K seen in the ring body frame
    radial_proj = dot(unit(st.N), st.n_K)  # e_r . n_K = sin(gamma_1), Wei 2020, eq. (13)
    m_body = rotate(st.M, -phi)
    psi = np.mod(np.arctan2(m_body[..., 1], m_body[..., 0]), 2.0 * np.pi)
    if model == "linear":
        sg = float(s)
        wg_ecc = sg * a[..., None] * n_h_body
        wg_profile = sg * a
        rod_ecc = sg * (rod_sign * a[..., None] * st.n_H + c[..., None] * st.n_K)
        rod_length = sg * (rod_sign * a * dot(e_rod, st.n_H) + c * dot(e_rod, st.n_K))
        ring_ecc = -sg * c[..., None] * n_k_body
        ring_form = sg * c
        ring_radial = sg * c * radial_proj
        ring_pitch = np.where(valid, 1.0 / design.pitch_radius, 0.0)
    else:
        n_k_swapped = np.stack([st.n_K[..., 1], st.n_K[..., 0]], -1)
        wg_ecc = a[..., None] * n_h_body
        wg_profile = a
        rod_ecc = a[..., None] * rotate(st.n_H, -phi) + c[..., None] * rotate(n_k_swapped, -eta)  # Wei 2020, eqs (5), (10)
        rod_length = a * dot(e_rod, st.n_H) + c * dot(e_rod, st.n_K)  # Wei 2020, eqs (6)-(7), (11)
        ring_ecc = c[..., None] * n_k_body  # Wei 2020, eqs (16)-(17)
        ring_form = c  # e_delta, Wei 2020, eq. (15)
        ring_radial = c * np.abs(radial_proj)  # R sin(gamma_1), Wei 2020, eq. (13)
        ring_pitch = c * np.sqrt(np.clip(1.0 - radial_proj**2, 0.0, 1.0))  # P cos(gamma_1), Wei 2020, eq. (14)
    return Coefficients(
        model, st, valid, psi, ring_space(design, st.phase, st.teeth), wg_ecc, wg_profile, rod_ecc, rod_length,
        ring_ecc, ring_form, ring_radial, ring_pitch,
    )
