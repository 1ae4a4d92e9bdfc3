"""The ``[load]`` table and the contact laws of the loaded drive (MODEL.md sect. 9).

Each movable tooth touches the wave generator (WG) at ``M`` and the ring at ``N``: two line
contacts of face width ``b`` between the roller (radius ``r``) and an actual profile. A contact
pushes and never pulls. Two laws relate the normal approach ``c`` [mm] (compression > 0) to the
normal force ``P`` [N]:

- ``linear``: ``P = k c`` with a given stiffness ``k`` [N/mm] per contact (verification, or a
  stiffness taken from a finite-element model of the real parts);
- ``hertz`` (default): Palmgren's approach--force relation of an elastic line contact between a
  steel roller and a steel raceway, ``c = 3.84e-5 P^0.9 / b^0.8`` [mm, N, mm] (A. Palmgren, *Ball
  and Roller Bearing Engineering*, 3rd ed., 1959; quoted in T. A. Harris and M. N. Kotzalas,
  *Rolling Bearing Analysis*, 5th ed., 2007, for one roller--raceway contact; it is also the
  line-contact relation of the roller-bearing stiffness models behind ISO/TS 16281). The relation is
  empirical for steel on steel (E = 206 GPa, nu = 0.3, both bodies) and independent of the radii,
  which enter only the pressure. For other materials the approach is scaled by
  ``(E*_steel / E*)^0.9``, the power with which it follows the force, since ``P / E*`` is what
  Hertz's theory makes the approach depend on; this scaling is our extension, stated in
  ``docs/load.md``.

The maximum Hertz pressure and the half-width of the contact band follow Hertz's theory of two
parallel cylinders (Johnson 1985, sect. 4.2: K. L. Johnson, *Contact Mechanics*):
``a = sqrt(4 P R' / (pi b E*))``, ``p0 = 2 P / (pi a b) = sqrt(P E* / (pi b R'))`` with
``1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2`` and ``R'`` the relative radius of the roller and the
profile (:mod:`swingdrive.load.solver`).

Default allowable pressure: 1500 MPa, the allowable (endurance-limit) contact stress
``sigma_Hlim`` of case-hardened wrought steel of quality MQ in ISO 6336-5:2016 (gear flanks, 1e7
cycles). Bearing-steel raceways tolerate more statically (ISO 76 bases the static rating of roller
bearings on 4000 MPa), but a reducer tooth is loaded every revolution, so the fatigue figure is
the one a datasheet should respect.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from swingdrive.exceptions import ConfigError

CONTACT_LAWS = ("hertz", "linear")
PARTS = ("roller", "wg", "ring")
LOAD_KEYS = ("torque", "rated_torque", "face_width", "contact_law", "contact_stiffness", "youngs_modulus",
             "poisson_ratio", "allowable_pressure", "structure_stiffness")

PAPER_RIG_TORQUE_NM = 20.0  # Wei 2020, sect. 6: the test rig's load [N·m]
STEEL_E_GPA = 206.0  # Young's modulus of hardened steel [GPa] (Palmgren's relation is for steel)
STEEL_NU = 0.3
ALLOWABLE_PRESSURE_MPA = 1500.0  # ISO 6336-5:2016, case-hardened wrought steel, quality MQ: sigma_Hlim
PALMGREN_COEFF = 3.84e-5  # [mm N^-0.9 mm^0.8] Palmgren 1959 (Harris & Kotzalas 2007): c = C P^0.9 / b^0.8
PALMGREN_FORCE_EXP = 0.9
PALMGREN_LENGTH_EXP = 0.8


def reduced_modulus(e1_gpa, nu1, e2_gpa, nu2) -> float:
    """Contact modulus ``E* = 1 / ((1-nu1^2)/E1 + (1-nu2^2)/E2)`` [MPa] from moduli in GPa."""
    return 1.0 / ((1.0 - nu1**2) / (e1_gpa * 1e3) + (1.0 - nu2**2) / (e2_gpa * 1e3))


STEEL_E_STAR_MPA = reduced_modulus(STEEL_E_GPA, STEEL_NU, STEEL_E_GPA, STEEL_NU)


@dataclass(frozen=True)
class LoadSpec:
    """The parsed ``[load]`` table: load, contact law, materials and limits of the loaded drive.

    Attributes
    ----------
    torque : float
        Transmitted torque of the loaded analyses [N·m]; default 20 (Wei 2020, sect. 6 rig load).
    rated_torque : float or None
        The rated torque ``T_R`` [N·m] of the datasheet; ``None``: the torque capacity.
    face_width : float
        Contact length ``b`` of each roller on the WG and on the ring [mm].
    contact_law : {"hertz", "linear"}
    contact_stiffness : float or None
        Stiffness of each contact [N/mm], ``linear`` law only (required there).
    youngs_modulus : dict
        Young's modulus [GPa] per part ``roller``, ``wg``, ``ring``.
    poisson_ratio : dict
        Poisson's ratio [-] per part.
    allowable_pressure : float
        Largest allowed maximum Hertz pressure ``p0`` [MPa].
    structure_stiffness : float or None
        Torsional stiffness of housing, shafts and bearings in series with the mesh [N·m/arcmin];
        ``None`` = rigid.
    """

    torque: float = PAPER_RIG_TORQUE_NM
    rated_torque: float | None = None
    face_width: float = 10.0
    contact_law: str = "hertz"
    contact_stiffness: float | None = None
    youngs_modulus: tuple = (("roller", STEEL_E_GPA), ("wg", STEEL_E_GPA), ("ring", STEEL_E_GPA))
    poisson_ratio: tuple = (("roller", STEEL_NU), ("wg", STEEL_NU), ("ring", STEEL_NU))
    allowable_pressure: float = ALLOWABLE_PRESSURE_MPA
    structure_stiffness: float | None = None

    def __post_init__(self):
        if self.contact_law not in CONTACT_LAWS:
            raise ConfigError(f"[load].contact_law={self.contact_law!r}: choose one of {', '.join(CONTACT_LAWS)}")
        if self.contact_law == "linear" and self.contact_stiffness is None:
            raise ConfigError("[load].contact_stiffness: required with contact_law = 'linear' (N/mm per contact)")
        for name in ("torque",):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v)):
                raise ConfigError(f"[load].{name}={v!r}: must be a finite number [N·m]")
        for name, unit in (("face_width", "mm"), ("allowable_pressure", "MPa")):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ConfigError(f"[load].{name}={v!r}: must be a positive number [{unit}]")
        for name, unit in (("rated_torque", "N·m"), ("contact_stiffness", "N/mm"), ("structure_stiffness", "N·m/arcmin")):
            v = getattr(self, name)
            if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ConfigError(f"[load].{name}={v!r}: must be a positive number [{unit}]")
        # accept dicts for convenience; store as sorted tuples so the spec stays hashable
        for name in ("youngs_modulus", "poisson_ratio"):
            v = getattr(self, name)
            if isinstance(v, dict):
                object.__setattr__(self, name, tuple((p, float(v[p])) for p in PARTS))

    @property
    def modulus(self) -> dict:
        """Young's modulus per part [GPa]."""
        return dict(self.youngs_modulus)

    @property
    def poisson(self) -> dict:
        """Poisson's ratio per part [-] (``roller``, ``wg``, ``ring``)."""
        return dict(self.poisson_ratio)

    def e_star(self, part: str) -> float:
        """Contact modulus ``E*`` [MPa] of the roller against ``part`` (``"wg"`` or ``"ring"``)."""
        e, nu = self.modulus, self.poisson
        return reduced_modulus(e["roller"], nu["roller"], e[part], nu[part])

    def to_dict(self) -> dict:
        """The spec as plain values in the ``[load]`` table's units ([N·m], [mm], [N/mm], [GPa], [MPa], [N·m/arcmin]).

        ``youngs_modulus`` and ``poisson_ratio`` are given as ``{part: value}`` dicts.
        """
        out = asdict(self)
        out["youngs_modulus"] = self.modulus
        out["poisson_ratio"] = self.poisson
        return out


# --- contact laws ---------------------------------------------------------------------------------


def palmgren_approach(force, face_width, e_star=STEEL_E_STAR_MPA):
    """Approach [mm] of one roller line contact under ``force`` [N] (Palmgren 1959).

    ``c = 3.84e-5 P^0.9 / b^0.8 (E*_steel / E*)^0.9`` with ``b`` the face width [mm] and ``E*``
    the contact modulus [MPa]; ``P <= 0`` gives 0.
    """
    p = np.maximum(np.asarray(force, dtype=float), 0.0)
    return palmgren_factor(face_width, e_star) * p**PALMGREN_FORCE_EXP


def palmgren_factor(face_width, e_star):
    """The factor ``C`` of Palmgren's law ``c = C P^0.9`` [mm N^-0.9] for face width ``b`` [mm] and contact
    modulus ``E*`` [MPa]: ``3.84e-5 / b^0.8 (E*_steel / E*)^0.9``."""
    return PALMGREN_COEFF / face_width**PALMGREN_LENGTH_EXP * (STEEL_E_STAR_MPA / e_star) ** PALMGREN_FORCE_EXP


def hertz_line_contact(force, relative_radius, face_width, e_star):
    """Maximum pressure ``p0`` [MPa] and half-width ``a`` [mm] of a Hertz line contact.

    Two parallel cylinders of relative radius ``R'`` [mm] pressed by ``P`` [N] over a length ``b``
    [mm] (Johnson 1985, eqs 4.43-4.45): ``a = sqrt(4 P R' / (pi b E*))``, ``p0 = 2 P / (pi a b)``.
    Zero force gives zero pressure and width.
    """
    p = np.maximum(np.asarray(force, dtype=float), 0.0)
    rr = np.asarray(relative_radius, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        half = np.sqrt(4.0 * p * rr / (np.pi * face_width * e_star))
        p0 = np.sqrt(p * e_star / (np.pi * face_width * rr))
    return np.where(p > 0, p0, 0.0), np.where(p > 0, half, 0.0)
