"""The paper's published numbers and criteria, in one place, each with where it is printed.

Source: Liao et al., "An Extended DMPs framework for Decoupled Quaternions
Learning and generalization", Chinese Journal of Mechanical Engineering 35:95
(2022): Table 2 ("Reachability and similarity of the generalized
quaternion-based orientations"), Table 3 ("... of the generalized positions"),
Sec. 2.4 "Evaluation indicators" (the satisfactory criteria; the paper's text
calls it section II-C) and Fig. 5 (its caption and discussion, Sec. 3.1).

The values are keyed by the experiments' column names (:mod:`.tables`) in the
units the paper prints: APE of positions in mm, AAE in degrees, RPE and the
PCCs dimensionless. Two oddities of the source are kept as printed, not
corrected:

- the angle's APE (0.0402) sits under the header "APE (mm)"; the paper gives
  no other unit for θ, so the number is shown under the tables' θ APE column
  as printed and flagged there;
- Table 3's Avg of PCCc z is printed 0.9999, while its rows R-G3 (0.9999,
  0.9998, 0.9998, 0.9994) average 0.9997 (the text says 0.999); the Avg is
  kept as printed.
"""

from __future__ import annotations

#: Where the published values come from (shown with them).
CITATION = "Liao et al. 2022, CJME 35:95"
ROWS = ("R", "G1", "G2", "G3", "Avg")

#: Table 2: the angle θ (APE, RPE, PCCc) and the axis v (AAE, PCCr), rows R, G1-G3, Avg.
TABLE2 = {
    "R": {"ape_theta_deg": 0.0402, "rpe_theta": 0.0035, "pccc_theta": 0.9992, "aae_deg": 0.2076, "pccr": 0.9994},
    "G1": {"ape_theta_deg": 0.0403, "rpe_theta": 0.0035, "pccc_theta": 0.9978, "aae_deg": 0.1224, "pccr": 0.9963},
    "G2": {"ape_theta_deg": 0.0401, "rpe_theta": 0.0035, "pccc_theta": 0.9979, "aae_deg": 0.1428, "pccr": 0.9935},
    "G3": {"ape_theta_deg": 0.0401, "rpe_theta": 0.0035, "pccc_theta": 0.9965, "aae_deg": 0.1551, "pccr": 0.9882},
    "Avg": {"ape_theta_deg": 0.0402, "rpe_theta": 0.0035, "pccc_theta": 0.9979, "aae_deg": 0.1570, "pccr": 0.9944},
}


def _position_row(ape: tuple, rpe: tuple, pcc: tuple) -> dict[str, float]:
    row = {}
    for name, values in (("ape_{}_mm", ape), ("rpe_{}", rpe), ("pccc_{}", pcc)):
        row.update({name.format(axis): value for axis, value in zip("xyz", values)})
    return row


#: Table 3: APE (mm), RPE and PCCc per position axis x, y, z, rows R, G1-G3, Avg.
TABLE3 = {
    "R": _position_row((1.3149, 1.8877, 0.7533), (0.0032, 0.1394, 0.0034), (0.9993, 0.9979, 0.9999)),
    "G1": _position_row((1.3127, 1.8956, 0.7528), (0.0032, 0.1399, 0.0034), (0.9980, 0.9077, 0.9998)),
    "G2": _position_row((1.3181, 1.8839, 0.7528), (0.0032, 0.1391, 0.0034), (0.9956, 0.9074, 0.9998)),
    "G3": _position_row((1.3161, 1.8787, 0.7522), (0.0032, 0.1387, 0.0034), (0.9985, 0.9026, 0.9994)),
    "Avg": _position_row((1.3155, 1.8865, 0.7528), (0.0032, 0.1393, 0.0034), (0.9976, 0.9289, 0.9999)),
}

#: The column whose published value carries a unit the paper prints oddly (module doc).
UNIT_AS_PRINTED = {"ape_theta_deg": "published under the header 'APE (mm)' for the angle"}

#: Fig. 5's satisfactory region (its caption and Sec. 3.1: "-5° - 5° AAE and 0.8-1 PCCr").
FIG5_AAE_MAX_DEG = 5.0
FIG5_PCC_R_MIN = 0.8
#: Sec. 2.4's (II-C's) satisfactory generalization: RPE below 0.005, APE within ±5°, PCCc and PCCr above 0.8.
SEC2C_RPE_MAX = 0.005
SEC2C_APE_MAX_DEG = 5.0
SEC2C_PCC_MIN = 0.8
