"""Runs every ```python block of the README, in order, in one namespace:
the Python the front door shows is run by CI (tests/python/check), and
each block must leave what its comments promise (asserted below)."""
import re
import sys

readme = open(sys.argv[1], encoding="utf-8").read()
blocks = re.findall(r"^```python\n(.*?)^```", readme, flags=re.S | re.M)
if not blocks:
    sys.exit(f"{sys.argv[1]}: no ```python block found")
scope = {}
for block in blocks:
    exec(compile(block, sys.argv[1], "exec"), scope)
# the README's run: S7's 102 steps, its wound closed to about 3.5 %
r = scope["r"]
assert len(r.series) == 102, len(r.series)
assert 0.03 < r.summary["final_wound_ratio"] < 0.04, r.summary["final_wound_ratio"]
print(f"README: {len(blocks)} Python block(s) run")
