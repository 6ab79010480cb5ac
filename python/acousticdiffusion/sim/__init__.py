"""DoA observation simulator that speaks ODAS's wire format (SSL/SST JSON at 125 Hz, separated audio).

``params`` holds the fitted behaviour (``[sim]`` in configs/synth.toml), ``doa`` the hop-by-hop model,
``odas_format`` the byte-exact ODAS serialization, ``stats`` the statistics shared by the fit and the
tests, ``fit`` the fit to the real captures (``acousticdiffusion sim-fit``) and ``report`` its page.
The closed-loop world, robot and follower are in ``acousticdiffusion.closedloop``. See docs/simulator.md.
"""
