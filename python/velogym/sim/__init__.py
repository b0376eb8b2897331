"""The model from Python: simulating a ride (:mod:`velogym.sim.simulation`), the
thesis's reproduction (:mod:`velogym.sim.reproduce`), plots (:mod:`velogym.sim.plots`),
the side view (:mod:`velogym.sim.render`), the fuzzy systems (:mod:`velogym.sim.fuzzy`)
and the numpy comparator (:mod:`velogym.sim.numpy_ride`)."""
