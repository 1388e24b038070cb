"""Bounds of identify's options (light: the command line checks them before numpy loads)."""

#: Most starts of a multi-start (:func:`ridecontrol.identification.identify`; each is drawn when it runs).
MAX_STARTS = 10_000
#: Largest relative spread of the further starts.
MAX_SPREAD = 10.0
