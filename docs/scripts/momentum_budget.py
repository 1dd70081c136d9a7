#!/usr/bin/env python3
"""The momentum budget of a channel run with a fiber (docs/fluid-fidelity.md).

Usage: momentum_budget.py RUN_DIR [CHANNEL_JSON]

RUN_DIR: a run of a paper case (its series.csv and case.toml). The laminar no-fiber wall force
is the exact start-up solution of u_t = g(t) + nu u_yy between no-slip walls (a sine series,
computed here from the case's H, rho, mu and g_x table); or, with CHANNEL_JSON, the one in the
channel.json of a `fibersph validate channel` run (its exact wall force every 0.05 s). Prints
the fiber drag and the wall force at u_mean = 0.5, 1.0, 1.5 m/s (mean over +-10 rows) beside
two laminar references: the no-fiber channel's at that time, and the Stokes layers under this
run's own u_mean(t), tau = mu * sum_j du_j / sqrt(pi nu (t - s_j)) over the rows (Duhamel's
integral of the impulsively started plate, both walls of length L; a few per cent below the
exact value, as the rows' increments sit at their intervals' middles) -- the reference for a
run whose plug is slowed by its fiber. Then, at the caption times of
the case's figure (Fig. 13, 14 or 15 for the 3.3, 5.0 or 8.0 cm fiber, by the fiber length in
case.toml; with the 3.3 cm case's early times 0.1 / 0.3 / 0.5 s, the only ones the paper gives)
u_mean against the caption and the impulses to then, with the u_mean the walls took beyond the
laminar no-fiber channel. Standard library only."""
import bisect, csv, json, sys
d = sys.argv[1]
rows = list(csv.DictReader(open(d + '/series.csv')))
col = lambda name: [float(r[k]) if r[k] else float('nan') for r in rows for k in r if k.startswith(name + ' [')]
t, u, dr, wf = col('t'), col('u_mean'), col('drag_x'), col('wall_force_x')

def case_number(case_toml, section, key):
    """The number `key` of `[section]` in a case.toml."""
    import re
    text = open(case_toml).read()
    sec = re.search(r'^\[' + section + r'\]\s*$(.*?)(?=^\[)', text + '\n[', re.S | re.M).group(1)
    return float(re.search(r'^' + key + r'\s*=\s*([^#\n]+)', sec, re.M).group(1))

def laminar_wall_force(case_toml, t_end, every=0.01, modes=4000, substeps=10):
    """The exact wall force [N/m] of the channel started from rest (both walls, length L)."""
    import math, re
    text = open(case_toml).read()
    num = lambda section, key: case_number(case_toml, section, key)
    length, height = num('domain', 'length'), num('domain', 'height')
    rho, mu = num('fluid', 'density'), num('fluid', 'viscosity')
    sec = re.search(r'^\[body_force\]\s*$(.*?)(?=^\[)', text + '\n[', re.S | re.M).group(1)
    g = re.search(r'^g_x\s*=\s*([^#\n]+)', sec, re.M).group(1).strip()
    pts = json.loads(g) if g.startswith('[') else [[0.0, float(g)]]
    def g_at(t):
        if t <= pts[0][0]: return pts[0][1]
        for (t0, g0), (t1, g1) in zip(pts, pts[1:]):
            if t <= t1: return g0 + (g1 - g0) * (t - t0) / (t1 - t0)
        return pts[-1][1]
    nu = mu / rho
    ns = range(1, 2 * modes, 2)
    lam = [nu * (n * math.pi / height) ** 2 for n in ns]
    b = [4.0 / (n * math.pi) for n in ns]
    k = [n * math.pi / height for n in ns]
    a = [0.0] * len(lam)
    h = every / substeps
    decay = [math.exp(-l * h) for l in lam]
    ts, ex, t = [0.0], [0.0], 0.0
    while t < t_end - 1e-12:
        for _ in range(substeps):
            g0, slope = g_at(t), (g_at(t + h) - g_at(t)) / h
            for i, l in enumerate(lam):
                e = decay[i]
                a[i] = a[i] * e + b[i] * (g0 * (1 - e) / l + slope * (h / l - (1 - e) / (l * l)))
            t += h
        ts.append(t)
        ex.append(2.0 * length * mu * sum(ai * ki for ai, ki in zip(a, k)))
    return ts, ex

if len(sys.argv) > 2:
    # The exact wall force from channel.json (every 0.05 s), interpolated linearly.
    ch = json.load(open(sys.argv[2]))
    ts = [0.0] + [c['t'] for c in ch['wall_force']]; ex = [0.0] + [c['exact'] for c in ch['wall_force']]
else:
    ts, ex = laminar_wall_force(d + '/case.toml', t[-1] if t else 0.0)

def exact(tt):
    i = min(max(bisect.bisect_left(ts, tt), 1), len(ts) - 1)
    return ex[i-1] + (ex[i] - ex[i-1]) * (tt - ts[i-1]) / (ts[i] - ts[i-1])
def stokes_under_run(i):
    """The laminar wall force [N/m] at row i under this run's own u_mean(t) (see above)."""
    import math
    num = lambda section, key: case_number(d + '/case.toml', section, key)
    length, mu = num('domain', 'length'), num('fluid', 'viscosity')
    nu = mu / num('fluid', 'density')
    mids = [(0.5 * (t[j] + t[j - 1]), u[j] - u[j - 1]) for j in range(1, i + 1)]
    return 2.0 * length * sum(mu * du / math.sqrt(math.pi * nu * (t[i] - s)) for s, du in mids if t[i] > s)
for target in [0.5, 1.0, 1.5]:
    i = next((k for k in range(len(u)) if u[k] >= target), None)
    if i is None: continue
    lo, hi = max(i - 10, 1), min(i + 10, len(t) - 1)   # +-10 ms means
    m = lambda c: sum(c[lo:hi]) / (hi - lo)
    st = stokes_under_run(i)
    print('u_mean %.1f at t %.3f: fiber drag %.1f N/m, walls %.2f N/m (laminar no-fiber at that t: %.2f; laminar under this u_mean(t): %.2f, walls / it = %.2f)' % (target, t[i], m(dr), m(wf), exact(t[i]), st, m(wf) / st))
# The captions of Figs. 13-15 (t [s], u_mean [m/s]) by fiber length [m].
CAPTIONS = {
    0.033: [(0.1, 0.091), (0.3, 0.335), (0.5, 0.616), (1.0, 1.403), (1.3, 1.988), (1.5, 2.428)],
    0.05: [(1.0, 1.497), (1.5, 2.671), (2.0, 3.644), (3.0, 5.103), (3.8, 6.573), (3.85, 6.586)],
    0.08: [(1.0, 1.609), (1.3, 2.198), (1.6, 2.780), (1.7, 2.992), (1.8, 3.271), (1.85, 3.455)],
}
def fiber_length(case_toml):
    import re
    m = re.search(r'^\[\[fiber\]\]\s*$.*?^length\s*=\s*([^#\n]+)', open(case_toml).read(), re.S | re.M)
    return float(m.group(1)) if m else None
length = fiber_length(d + '/case.toml')
captions = next((c for l, c in CAPTIONS.items() if length is not None and abs(l - length) < 1e-6), [])
if not captions:
    print('no caption times for a fiber of length %s m (the paper has them for 0.033, 0.05, 0.08)' % length)
for tc, cap in captions:
    i = min(range(len(t)), key=lambda k: abs(t[k] - tc))
    if abs(t[i] - tc) > 1e-3: continue
    wi = sum(wf[k] * (t[k] - t[k-1]) for k in range(1, i + 1))
    we = sum(exact(t[k]) * (t[k] - t[k-1]) for k in range(1, i + 1))
    di = sum(dr[k] * (t[k] - t[k-1]) for k in range(1, i + 1))
    # 36 kg per m: the fluid of the paper's 0.4 m x 0.09 m channel at 1000 kg/m^3.
    print('t %.1f: u_mean %.4f (caption %.3f, %+.1f %%); impulses: fiber %.2f, walls %.3f (laminar %.3f) N s/m; wall excess = %.4f m/s of u_mean' % (tc, u[i], cap, 100 * (u[i] / cap - 1), di, wi, we, (wi - we) / 36.0))
