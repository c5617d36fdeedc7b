"""probrob-plugin-demo: what a third-party package adds to probrob through entry points.

* ``probrob.estimators.corridor`` and ``.short_corridor``: ``metropolis_pf``, probrob's
  corridor particle filter with this package's Metropolis resampler
  (:mod:`probrob_plugin_demo.kernels`);
* ``probrob.scenarios``: ``short_corridor``, the corridor lecture in a 12 m corridor with
  three doors (:mod:`probrob_plugin_demo.scenario`);
* ``probrob.worlds``: the folder :mod:`probrob_plugin_demo.worlds` (``short_corridor.toml``);
* ``probrob.exercises``: the folder :mod:`probrob_plugin_demo.exercises`
  (``metropolis_resampling``);
* ``probrob.estimators.corridor``: ``broken_filter``, whose module fails to import, to show
  that a broken plug-in is one error line and the rest still works.

Only probrob's public API is used.
"""
