"""Time budgets of the planner's stages (light: the command line's parser reads them)."""

__all__ = ["DEFAULT_SAMPLE_TIME_S"]

#: Seconds the sampler may take by default (``--sample-time``): plans of the shipped suites
#: sample in well under 20 s; a hand that does not suit the object (or wrong units) would
#: otherwise draw all ``ATTEMPTS_PER_SAMPLE`` x ``samples`` placements, which on a fine mesh
#: with a URDF hand took 11 minutes.  A plan stopped by it says so (and, depending on the
#: machine's speed, is not reproducible byte for byte).
DEFAULT_SAMPLE_TIME_S = 120.0
