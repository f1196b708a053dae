"""The VNMC's numbers: its virtual muscles' constants, its 50 parameters (names, the authors' scales, units)
and the centre of the ``vnmc50`` search box, and the map from the space's multipliers to physical gains.

Kept apart from the controller and the muscle dynamics (``vnmc_controller``, ``muscles``, which compile
with numba) so that whatever only needs the space's names and bounds imports no compiler.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

DEG = math.pi / 180.0


@dataclass(frozen=True)
class MuscleConstants:
    name: str
    f_max: float  # N
    l_opt: float  # optimal fibre length, m
    l_slack: float  # tendon slack length, m


# Geyer and Herr's human values as used for ATRIAS' virtual leg (atrias.md).
MUSCLES: tuple[MuscleConstants, ...] = (
    MuscleConstants("HFL", 2000.0, 0.11, 0.10),
    MuscleConstants("GLU", 1500.0, 0.11, 0.13),
    MuscleConstants("HAM", 3000.0, 0.10, 0.31),
    MuscleConstants("RF", 1200.0, 0.08, 0.35),
    MuscleConstants("VAS", 6000.0, 0.08, 0.23),
    MuscleConstants("BFSH", 350.0, 0.12, 0.10),
)
NAMES = tuple(m.name for m in MUSCLES)
HFL, GLU, HAM, RF, VAS, BFSH = range(6)


@dataclass(frozen=True)
class VnmcGains:
    """The 50 reflex parameters as physical values (angles in rad), in ``spaces.VNMC_PARAMETERS`` order."""

    theta0: float
    alpha0: float
    alpha_cd: float
    alpha_cv: float
    l_clr: float
    st_pres: tuple[float, ...]  # HFL, GLU, HAM, RF, VAS, BFSH
    st_fgain_vas: float
    st_phik0: float
    st_phikgain_vas: float
    st_phikgain_bfsh: float
    st_gainth_hfl: float
    st_gaindth_hfl: float
    st_gainth_glu: float
    st_gaindth_glu: float
    st_sgain_glu_ham: float
    st_sgain_cglu_hfl: float
    st_sgain_cham_hfl: float
    st_sgain_chfl_glu: float
    st_sgain_crf_glu: float
    sw_pres: tuple[float, ...]
    sw_a_del: float
    sw_da_del: float
    sw_alpgain_hfl: float
    sw_dalpgain_hfl: float
    sw_alpgain_glu: float
    sw_dalpgain_glu: float
    sw_dalpgain_bfsh: float
    sw_dphikgain_rf: float
    sw_srf_thr: float
    sw_sgain_rf_vas: float
    sw_dphikgain_bfsh: float
    sw_alpgain_ham: float
    sw_sgain_ham_bfsh: float
    sw_sham_thr: float
    sw_phihgain_hfl: float
    sw_phihgain_glu: float
    sw_phik0: float
    sw_phikgain_vas: float
    tr_st_sup: float
    tr_sw: float

    @classmethod
    def from_multipliers(cls, p: Sequence[float], centre: Sequence[float] | None = None) -> VnmcGains:
        """From the space's 50 multipliers (1: the centre): each value is p x centre x the authors' scale
        (``PARAMETERS``); the two knee thresholds are 180 deg - 5 deg x p x centre; angles in radians.
        ``centre``: another centre than ``CENTRE`` (for tuning it)."""
        if len(p) != len(PARAMETERS):
            raise ValueError(f"the VNMC takes {len(PARAMETERS)} multipliers, got {len(p)}")
        v = []
        for (_, scale, unit, _), c, x in zip(PARAMETERS, centre or CENTRE, p, strict=True):
            value = float(x) * c * scale
            if unit == "knee":
                value = 180.0 - value
            v.append(value * DEG if unit in ("deg", "deg/m", "deg s/m", "deg/s", "knee") else value)
        return cls(*v[0:5], tuple(v[5:11]), *v[11:24], tuple(v[24:30]), *v[30:50])


# The 50 parameters (``../shared/reference/vnmc.md``, the authors' order): name, the authors' scale, its
# unit ("knee": the value is 180 deg - scale x p), what it does.
_F_VAS = MUSCLES[VAS].f_max
PARAMETERS: tuple[tuple[str, float, str, str], ...] = (
    ("theta0", 10.0, "deg", "trunk lean target"),
    ("alpha0", 70.0, "deg", "target leg angle at touch-down"),
    ("alpha_cd", -5.0, "deg/m", "leg angle per m of the stance foot behind the CoM"),
    ("alpha_cv", -5.0, "deg s/m", "leg angle per m/s over the target speed"),
    ("l_clr", 0.924, "ratio", "swing clearance: knee flexion until the leg is this x the stance leg"),
    *((f"St_PreS_{m}", v, "", f"stance pre-stimulation of {m}")
      for m, v in zip(("HFL", "GLU", "HAM", "RF", "VAS", "BFSH"), (0.05, 0.05, 0.05, 0.01, 0.08, 0.02), strict=True)),
    ("St_FGain_VAS", 1.1 / _F_VAS, "1/N", "VAS positive force feedback (compliant leg)"),
    ("St_phiK0", 5.0, "knee", "knee angle past which stance stops its extension"),
    ("St_phiKGain_VAS", 10.0, "1/rad", "VAS inhibition past St_phiK0"),
    ("St_phiKGain_BFSH", 5.0, "1/rad", "BFSH excitation past St_phiK0"),
    ("St_GainTh_HFL", 1.0, "1/rad", "trunk balance: HFL on the trunk's lean"),
    ("St_GainDTh_HFL", 0.3, "s/rad", "trunk balance: HFL on its pitch rate"),
    ("St_GainTh_GLU", 1.0, "1/rad", "trunk balance: GLU on the trunk's lean"),
    ("St_GainDTh_GLU", 0.3, "s/rad", "trunk balance: GLU on its pitch rate"),
    ("St_SGainGLU_HAM", 1.0, "", "trunk balance: HAM following GLU"),
    ("St_SGainCGLU_HFL", 0.1, "", "stance HFL from the swing leg's GLU"),
    ("St_SGainCHAM_HFL", 0.1, "", "stance HFL from the swing leg's HAM"),
    ("St_SGainCHFL_GLU", 0.1, "", "stance GLU from the swing leg's HFL"),
    ("St_SGainCRF_GLU", 0.1, "", "stance GLU from the swing leg's RF"),
    *((f"Sw_PreS_{m}", v, "", f"swing pre-stimulation of {m}")
      for m, v in zip(("HFL", "GLU", "HAM", "RF", "VAS", "BFSH"), (0.01, 0.01, 0.01, 0.01, 0.01, 0.02), strict=True)),
    ("Sw_a_del", 25.0, "deg", "late swing within this of the target leg angle"),
    ("Sw_da_del", -180.0, "deg/s", "late swing once the forward swing slows past this"),
    ("Sw_alpGain_HFL", 3.0, "1/rad", "swing hip: HFL on the leg's angle error"),
    ("Sw_dalpGain_HFL", 0.5, "s/rad", "swing hip: HFL on the leg's angle rate"),
    ("Sw_alpGain_GLU", 0.5, "1/rad", "swing hip: GLU on the leg's overshoot"),
    ("Sw_dalpGain_GLU", 0.5, "s/rad", "swing hip: GLU on the forward swing's rate"),
    ("Sw_dalpGain_BFSH", 1.0, "s/rad", "knee i: BFSH flexes the knee as the leg swings"),
    ("Sw_dphiKGain_RF", 0.1, "s/rad", "knee ii: RF on the knee's flexion rate"),
    ("Sw_SRF_thr", 0.1, "", "knee ii: RF stimulation past which VAS joins"),
    ("Sw_SGainRF_VAS", 0.1, "", "knee ii: VAS from RF"),
    ("Sw_dphiKGain_BFSH", 1.0, "s/rad", "knee ii: BFSH on the knee's extension rate"),
    ("Sw_alpGain_HAM", 3.0, "1/rad", "knee iii: HAM brakes the leg past its target"),
    ("Sw_SGainHAM_BFSH", 0.5, "", "knee iii: BFSH from HAM"),
    ("Sw_SHAM_thr", 0.65, "", "knee iii: HAM stimulation past which BFSH joins"),
    ("Sw_phiHGain_HFL", 0.4, "1/rad", "stance preparation: HFL on the leg's angle error"),
    ("Sw_phiHGain_GLU", 0.4, "1/rad", "stance preparation: GLU on the leg's overshoot"),
    ("Sw_phiK0", 5.0, "knee", "stance preparation: the knee angle VAS extends to"),
    ("Sw_phiKGain_VAS", 0.3, "1/rad", "stance preparation: VAS on the knee's bend"),
    ("Tr_St_sup", 1.0, "", "transition: stance reflexes fade with the other leg's load"),
    ("Tr_Sw", 1.0, "", "transition: HFL and BFSH start the swing"),
)
# The search box's centre, as multipliers of the authors' scales, tuned on this simulator as the paper did
# (benchmarks/vnmc_centre.py, BENCHMARKS.md "VNMC centre"): walker^-0.2, on the line from a CMA-ES walker
# through all 1. It falls 7 steps after the switch, and about 4% of the box around it walks. p = 1 is
# this centre.
CENTRE: tuple[float, ...] = (
    1.156, 1.025, 1.3, 1.039, 0.865, 0.9907, 1.165, 1.08, 1.034, 0.8857, 1.203, 1.018, 1.029, 1.049, 1.236,
    0.9052, 1.067, 1.025, 0.9864, 0.8608, 0.9697, 1.123, 1.114, 0.7331, 0.793, 1.275, 0.9961, 1.12, 0.8941,
    0.8454, 1.192, 0.9501, 0.8894, 0.8832, 0.9656, 1.199, 1.061, 1.216, 0.745, 0.8064, 1.037, 0.7796, 1.272,
    1.039, 0.9087, 0.983, 0.8539, 1.116, 1.196, 1.277,
)


