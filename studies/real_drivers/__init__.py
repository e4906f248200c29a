"""Real drivers: the human decision test on the INTERACTION roundabouts' development recordings
(:mod:`studies.real_drivers.report`)."""
