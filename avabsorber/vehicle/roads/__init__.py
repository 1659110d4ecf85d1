"""The road: intensities (ISO 8608, the paper's Table 2), profiles and events, road tracks and the wheelbase delay.
"""

__all__: list = []
