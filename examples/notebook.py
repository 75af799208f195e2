# %% [markdown]
# # fixvise in a notebook
#
# A plain script in jupytext's "percent" format: run it with `python examples/notebook.py`,
# or open it as a notebook (`jupytext --to notebook examples/notebook.py`). The tests run
# it as it is (tests/test_notebook.py). Output files go to `$FIXVISE_EXAMPLE_OUT`
# (default: a new temporary folder), the store to `$FIXVISE_EXAMPLE_DB` (default: a
# SQLite file there).

# %%
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import fixvise

HERE = Path(__file__).resolve().parent
OUT = Path(os.environ.get("FIXVISE_EXAMPLE_OUT") or tempfile.mkdtemp(prefix="fixvise-"))
KIT = HERE / "kits" / "metric-10.json"

# %% [markdown]
# ## One part: every configuration, ranked

# %%
wedge = fixvise.enumerate(HERE / "parts" / "wedge.json", KIT).rank()
print(wedge.counts)
frame = wedge.configurations_frame()
print(frame.head())
# the same table for people: fixture ids, degrees, units in the column names
print(wedge.configurations_frame(for_people=True).head(3).T)

# %% [markdown]
# ## A family: shared fixtures, the changeover plan, its peg moves

# %%
parts = ["wedge", "lbracket", "plate-with-hole"]
results = [wedge] + [fixvise.enumerate(HERE / "parts" / f"{p}.json", KIT) for p in parts[1:]]
fam = fixvise.family(results)
shared = fam.shared_frame(for_people=True)
print(shared.head())
plan = fam.plan_frame(for_people=True)
print(plan)
print(fam.moves_frame())
fam.sheet(OUT / "family-plan.html")
fam.sheet(OUT / "family-plan.pdf")
plan.to_csv(OUT / "family-plan.csv", index=False)

# %% [markdown]
# ## The store: plan the example PLM drop, then read fixtures, metrics and plans

# %%
db = os.environ.get("FIXVISE_EXAMPLE_DB") or f"sqlite:///{OUT / 'example.sqlite3'}"
# `fixvise plan` enumerates, ranks and stores every part of the drop and plans its
# families, in worker processes (in a notebook: `!fixvise plan examples/drop-demo --db ...`)
cli = [sys.executable, "-m", "fixvise.cli"]
subprocess.run([*cli, "db", "upgrade", "--db", db], check=True)
subprocess.run([*cli, "plan", str(HERE / "drop-demo"), "--db", db, "--workers", "1"], check=True)
with fixvise.store(db) as st:
    print(st.parts())
    fixtures = st.fixtures("DEMO-100")  # best first by the stored F_com
    print(fixtures.head())
    print(st.metrics("DEMO-100").head())
    demo = fixvise.family(st, "DEMO")
    print(demo.plan_frame(for_people=True))
    print(demo.unfixturable_frame())
    demo.sheet(OUT / "demo-plan.pdf")

print(f"wrote {sorted(p.name for p in OUT.iterdir())} to {OUT}")
