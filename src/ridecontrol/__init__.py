"""ridecontrol: ride control of a quarter-car with a hysteretic suspension."""
