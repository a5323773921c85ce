"""
Flying the expendable through a max-q gust
==========================================

The bundled XS-1 expendable with its tuned controller as a 100 Hz flight computer, flown from
55 s to 80 s through the bundled illustrative headwind profile and a 1-cos headwind gust at
max q: the time-varying nonlinear plant with its four slosh pendula and bending mode, the
servo with its position and rate limits.  ``gnc-slosh simulate expendable
expendable_gust_scenario`` flies the whole ascent and writes the report, the Parquet time
history and this figure.
"""

import dataclasses

from gnc_slosh import load_vehicle
from gnc_slosh.description.bundled import bundled_path
from gnc_slosh.description.scenario import load_scenario
from gnc_slosh.plotting import simulation_plot
from gnc_slosh.simulation import requirement_verdicts, simulate

vehicle = load_vehicle(bundled_path("expendable"))
scenario = load_scenario(bundled_path("expendable_gust_scenario", "scenario"))
scenario = dataclasses.replace(scenario, start=55.0, end=80.0)
result = simulate(vehicle, scenario)
for v in requirement_verdicts(result):
    print(f"{v.name:15s} peak {v.peak:10.4g} {v.unit:7s} at {v.time:6.2f} s, "
          f"limit {v.limit:.4g}: {'met' if v.ok else 'VIOLATED'}")

# %%
simulation_plot(result, title="XS-1, tuned controller, max-q gust (55-80 s)")
