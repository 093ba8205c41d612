"""Anthropometric tables of the wearer's arm (de Leva 1996), docs/design.md §5."""

from __future__ import annotations

import numpy as np

from exo_gym.model import PAYLOAD_SEGMENTS

#: The arm segments, proximal to distal (the keys of ``exo_gym.model.PAYLOAD_SEGMENTS``).
SEGMENTS: tuple[str, ...] = tuple(PAYLOAD_SEGMENTS)
#: Their payload body names in an MJCF (the values of ``exo_gym.model.PAYLOAD_SEGMENTS``).
SEGMENT_BODIES: tuple[str, ...] = tuple(PAYLOAD_SEGMENTS.values())

# de Leva (1996), Table 4 (adjustments of Zatsiorsky-Seluyanov). Per sex, per segment (upper arm, forearm,
# hand): mass fraction of body mass, CoM from the proximal joint as a fraction of segment length, radii of
# gyration (sagittal, transverse, longitudinal) as fractions of segment length, mean segment length (m).
DE_LEVA: dict[str, dict[str, np.ndarray]] = {
    "male": {
        "mass_fraction": np.array([0.0271, 0.0162, 0.0061]),
        "com_fraction": np.array([0.5772, 0.4574, 0.7900]),
        "gyration": np.array([[0.285, 0.269, 0.158], [0.276, 0.265, 0.121], [0.628, 0.513, 0.401]]),
        "length": np.array([0.2817, 0.2689, 0.0862]),
    },
    "female": {
        "mass_fraction": np.array([0.0255, 0.0138, 0.0056]),
        "com_fraction": np.array([0.5754, 0.4559, 0.7474]),
        "gyration": np.array([[0.278, 0.260, 0.148], [0.261, 0.257, 0.094], [0.531, 0.454, 0.335]]),
        "length": np.array([0.2751, 0.2643, 0.0780]),
    },
}
