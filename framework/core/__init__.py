"""The loop and its contracts: what every run is, whatever robot or link it runs on.

- values: ``types`` (Measurement, Estimate, ReferenceSample), ``errors``, ``outcomes`` (what ends
  a run), ``clock``, ``channels`` (sensor channels by name);
- parameters and plugins: ``params`` (frozen dataclasses from TOML tables), ``toml``,
  ``registry`` (plugins by entry-point name), ``context`` (what every plugin is built with);
- the plugin bases: ``observer``, ``controller``, ``reference``, ``transport``, ``tuner``, and
  ``gains`` (Ackermann's formula, eq. 15);
- the loop: ``tick`` (one period, the only one), ``loop`` (the ticks of a run, its log),
  ``reference_schedule`` (the reference on the loop's clock), ``realtime`` (pacing);
- ``build_cache``, ``stderr_capture``: what compiling and quieting C libraries need.

It depends on nothing of biped_adrc but ``logs``.
"""
