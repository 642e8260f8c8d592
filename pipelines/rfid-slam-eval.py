#!/usr/bin/python3
"""rfidslam accuracy against pipesim truth (pipelines/rfid-slam-sweep.sh).
  rfid-slam-eval.py DEPLOY POSES TAGS NAME SEED  -> one CSV row
  rfid-slam-eval.py --table OUT                  -> summary tables of OUT/*.csv"""
import csv, glob, os, sys
import numpy as np

def row(dep, poses, tags, name, seed):
    tr = np.genfromtxt(dep + '/truth/pose.csv', delimiter=',', names=True)
    p = np.genfromtxt(poses, delimiter=',', names=True)
    truth = np.interp(p['t_s'], tr['t_s'], tr['chainage_m'])
    e = np.abs(p['chainage_m'] - truth)
    tt = {r['epc']: float(r['chainage_m']) for r in csv.DictReader(open(dep + '/truth/tags.csv'))}
    te = np.array([abs(float(r['chainage_m']) - tt[r['epc']]) for r in csv.DictReader(open(tags))])
    enc = np.genfromtxt(dep + '/odometry/encoder.csv', delimiter=',', names=True)
    meta = open(dep + '/deployment.yml').read()
    start = float(meta.split('start_chainage_m:')[1].split()[0])
    direction = int(meta.split('direction:')[1].split()[0])
    ee = np.abs(start + direction * np.interp(p['t_s'], enc['t_s'], enc['distance_m']) - truth)
    print(f"{name},{seed},{e.mean()*1000:.2f},{np.percentile(e,95)*1000:.2f},{e.max()*1000:.2f},"
          f"{te.mean()*1000:.2f},{te.max()*1000:.2f},{len(te)},{ee.mean()*1000:.2f},{p['std_m'].mean()*1000:.2f}")

def table(out):
    cols = ['name', 'seed', 'traj_mae_mm', 'traj_p95_mm', 'traj_max_mm', 'tag_mae_mm', 'tag_max_mm', 'tags',
            'encoder_mae_mm', 'mean_std_mm']
    print('| run | n | trajectory MAE mm (mean ± std over runs) | p95 | max | tag MAE mm | tag max | tags | encoder-only MAE mm |')
    print('|---|---|---|---|---|---|---|---|---|')
    for f in sorted(glob.glob(out + '/*.csv')):
        name = os.path.basename(f)[:-4]
        if name.startswith(('tmp', 'map')): continue
        rows = [r for r in csv.reader(open(f)) if len(r) == len(cols)]
        errs = sum(1 for r in csv.reader(open(f)) if len(r) == 3)
        if not rows:
            print(f'| {name} | 0 | all {errs} failed |'); continue
        a = np.array([[float(x) for x in r[2:]] for r in rows])
        m, s = a.mean(0), a.std(0)
        print(f'| {name} | {len(rows)}{" (+%d errors)" % errs if errs else ""} | {m[0]:.1f} ± {s[0]:.1f} | {m[1]:.1f} | '
              f'{a[:,2].max():.1f} | {m[3]:.1f} ± {s[3]:.1f} | {a[:,4].max():.1f} | {m[5]:.0f} | {m[6]:.0f} ± {s[6]:.0f} |')

def table41(out):
    """Thesis Table 4.1 layout: per-run MAE, mean and std over the runs."""
    def load(name):
        f = f'{out}/{name}.csv'
        if not os.path.exists(f): return None
        rows = [r for r in csv.reader(open(f)) if len(r) == 10]
        return np.array([[float(x) for x in r[2:]] for r in rows]) if rows else None
    seeds, rssi, pf = load('seeds'), load('seeds_rssi'), load('pf_true')
    if seeds is None: return
    print()
    print(f'Table 4.1 layout ({len(seeds)} runs; mean / std over the runs of each run\'s MAE):')
    print('| method | position error mean / mm | std / mm | tag error mean / mm | std / mm |')
    print('| --- | --- | --- | --- | --- |')
    print(f'| encoder based (odometry/encoder.csv) | {seeds[:,6].mean():.1f} | {seeds[:,6].std():.1f} | | |')
    if pf is not None:
        print(f'| pflocalise with the true tags (lab GP moved onto truth/tags.csv) | {pf[:,0].mean():.1f} | {pf[:,0].std():.1f} | (given) | |')
    if rssi is not None:
        print(f'| rfidslam, RSSI only (kernel lab model) | {rssi[:,0].mean():.1f} | {rssi[:,0].std():.1f} | {rssi[:,3].mean():.1f} | {rssi[:,3].std():.1f} |')
    print(f'| **rfidslam** (lab GP model, RSSI + phase) | **{seeds[:,0].mean():.1f}** | {seeds[:,0].std():.1f} | **{seeds[:,3].mean():.1f}** | {seeds[:,3].std():.1f} |')

if sys.argv[1] == '--table':
    table(sys.argv[2])
    table41(sys.argv[2])
else: row(*sys.argv[1:6])
