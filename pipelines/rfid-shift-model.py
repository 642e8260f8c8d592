#!/usr/bin/python3
"""A gptrain model moved onto other tag positions (pipelines/rfid-slam-sweep.sh).
  rfid-shift-model.py MODEL TAGS OUT
Each channel's chainages (tag_chainage_m, support_m, rssi.x_m, phase.x_m, phase.x0_m) are shifted
by (TAGS' chainage - the model's tag chainage) of its EPC: a lab model then describes the field
tags at their TAGS positions (e.g. truth/tags.csv: pflocalise with the true tags, the thesis's
known-terrain column beside rfidslam). Channels whose EPC TAGS lacks are dropped."""
import csv, json, sys

model, tags, out = sys.argv[1:4]
m = json.load(open(model))
at = {r['epc'].upper(): float(r['chainage_m']) for r in csv.DictReader(open(tags))}
keep = []
for c in m['channels']:
    if c['epc'].upper() not in at or c['tag_chainage_m'] is None:
        continue
    d = at[c['epc'].upper()] - c['tag_chainage_m']
    c['tag_chainage_m'] += d
    c['support_m'] = [v + d for v in c['support_m']]
    c['rssi']['x_m'] = [v + d for v in c['rssi']['x_m']]
    if c.get('phase'):
        c['phase']['x_m'] = [v + d for v in c['phase']['x_m']]
        c['phase']['x0_m'] += d
    keep.append(c)
if not keep:
    sys.exit(f'{tags}: none of the model\'s EPCs is listed')
m['channels'] = keep
m.setdefault('provenance', {})
if isinstance(m['provenance'], dict):
    m['provenance']['shifted_to_tags'] = tags
json.dump(m, open(out, 'w'))
