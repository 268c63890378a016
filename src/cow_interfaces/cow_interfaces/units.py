"""Units at the boundaries.

Internal unit system of the 0D parts (network 0D, CAM, heart, inversion): pressure mmHg, flow
mL/s, volume mL, resistance mmHg·s/mL, compliance mL/mmHg, time s. Geometry and the 1D solver use
SI (m, Pa, m³/s, Pa·s). Messages carry the 0D units (stated in every axis label)."""

MMHG_PA = 133.322387415        # 1 mmHg in Pa
ML_M3 = 1.0e-6                 # 1 mL in m³
MM_M = 1.0e-3                  # 1 mm in m
#: 1 mmHg·s/mL expressed in Pa·s/m³
RES_MMHG_S_ML = MMHG_PA / ML_M3


def pa_to_mmhg(p):
    return p / MMHG_PA


def mmhg_to_pa(p):
    return p * MMHG_PA


def m3s_to_mls(q):
    return q / ML_M3


def mls_to_m3s(q):
    return q * ML_M3


def res_si_to_mmhg(r):
    """Pa·s/m³ → mmHg·s/mL."""
    return r / RES_MMHG_S_ML


def res_mmhg_to_si(r):
    """mmHg·s/mL → Pa·s/m³."""
    return r * RES_MMHG_S_ML
