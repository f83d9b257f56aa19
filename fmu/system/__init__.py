"""Co-simulation of several components on one integer tick clock: the semantics the master
and the chains share. :mod:`.master` steps them (the equations are in its docstring),
:mod:`.schedule` says who is due at which tick and from when each step's outputs are seen
(the due-slot tables, also the native chain's), :mod:`.ticks` turns seconds into ticks,
:mod:`.step_times` keeps each component's step times, :mod:`.observer` is what a run
tells, :mod:`.execution` holds the execution-time models and :mod:`.jobs` the jobs of a
component (or Gauss-Seidel group) that has one (the master's rules (R) to (A))."""
