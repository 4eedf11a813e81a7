"""`subt_challenge`: a SubT Challenge run as DARPA received it, for scoring data in darpa.

In the Challenge a robot localised itself to the DARPA gate, so what reached DARPA was
already in the `darpa` frame: artifact reports (a type and a position) that DARPA's
scorer answered with its verdict, and map updates (PointCloud2 in `darpa`). A bag of
such a run has nothing to align, no fiducial sightings and no TF. This one is made the
way such a bag is made:

- the course: two drifts of the sim's tunnel (`sim.tunnel`, 4 m wide, 3 m high, rough
  walls, niches, timber; flat floor at z = 0): `main` from the gate along +x for 50 m,
  `branch` from x = 30 m along +y for 25 m; its surfaces sampled every 0.2 m are the
  survey (`subt_challenge_survey.pcd`, PCD binary_compressed, as DARPA ships them);
- eleven artifacts in it (DARPA's scorer knows them by model name, `rescue_randy_1`,
  `backpack_2`, ...); DARPA's published list of them (`subt_challenge_artifacts.csv`,
  map_analysis's `artifacts.csv` layout: `type x y z`, tabs and spaces, its type names:
  `survivor`, `extinguisher`, `phone`, `cube`, `gas`, ...) is the scorer's survey to the
  millimetre, except that the survivor was re-surveyed 0.6 m further along the drift and
  the vent is missing from it;
- the robot drives the drifts at 1.5 m/s (54 s); every 3 s it sends a map update on
  `/cloud` (frame `darpa`): the surveyed points within 5 m of its path since the last
  update that no update held yet, with 3 cm of noise, plus 20 ghost points 5 m above its
  path (farther than any tolerance from the survey: known deviation);
- it reports 14 artifacts on `/subt/artifact_reports` as DARPA's scoring message
  (`darpa_reports.ARTIFACT_REPORT_DEFINITION`, type `subt_ros/ArtifactReport`, written
  with that definition as rosbag records it), each with DARPA's verdict computed here by
  DARPA's rule on the scorer's survey (the closest artifact of the reported type; a point
  when it is within strictly less than 5 m and not found before). Types as teams wrote
  them (`Survivor`, `Cell Phone`, `Fire Extinguisher`, `cube`, `radio`, ...). Two
  verdicts must differ from a scoring against the published list: the survivor's (4.80 m
  to the scorer's survivor, 5.38 m to the published one) and the vent's (none in the
  list); every other report agrees.

Also written: `subt_challenge_reports.csv` (the same reports as `time,type,x,y,z`, CSV)
and `subt_challenge.truth.json` (every artifact, report and map message as generated).
Everything is integer arithmetic, IEEE + - * / and sqrt, or `core.portable`: the same
bytes on any x86-64 machine.
"""

import json
import os

import numpy as np

from ..offline import darpa_reports
from ..bags import ros1_messages
from . import bagwriting, tunnel, tunnel_cloud
from ..core import portable
from ..core.course import Drift

NAME = 'subt_challenge'
GENERATOR = 'make_challenge_run'
T0_NS = 1632600000 * 1000000000          # 2021-09-25, the Final's week
SEED = 7
DRIFTS = (Drift('main', [(0.0, 0.0), (50.0, 0.0)]), Drift('branch', [(30.0, 0.0), (30.0, 25.0)]))
SURVEY_SPACING = 0.2
SPEED = 1.5                               # m/s
WAYPOINTS = ((1.0, 0.0), (45.0, 0.0), (30.0, 0.0), (30.0, 22.0))
SENSOR_Z = 0.5                            # m above the floor
PATH_STEP_S = 0.1
MAP_PERIOD_S = 3.0
MAP_RADIUS = 5.0
MAP_NOISE = 0.03
GHOSTS = 20
GHOST_LIFT = 5.0
REPORTS_TOPIC = darpa_reports.DEFAULT_TOPIC
CLOUD_TOPIC = '/cloud'
CLOUD_FRAME = 'darpa'

#: (model name, DARPA's type, the published list's name, position in darpa (m))
ARTIFACTS = (
    ('rescue_randy_1', 'survivor', 'survivor', (8.0, -1.5, 0.3)),
    ('backpack_1', 'backpack', 'backpack', (14.0, 1.6, 0.2)),
    ('cube_1', 'cube', 'cube', (20.0, -1.6, 1.2)),
    ('gas_1', 'gas', 'gas', (26.0, 1.7, 1.8)),
    ('rope_1', 'rope', 'rope', (38.0, -1.5, 0.1)),
    ('helmet_1', 'helmet', 'helmet', (44.0, 1.4, 0.2)),
    ('drill_1', 'drill', 'drill', (31.5, 8.0, 0.4)),
    ('extinguisher_1', 'fire_extinguisher', 'extinguisher', (28.5, 14.0, 0.9)),
    ('phone_1', 'cell_phone', 'phone', (31.4, 19.0, 1.0)),
    ('backpack_2', 'backpack', 'backpack', (28.6, 22.0, 0.3)),
    ('vent_1', 'vent', 'vent', (30.0, 24.3, 2.6)),
)
#: the published list's differences from the scorer's survey
RESURVEYED = {'rescue_randy_1': (0.6, 0.0, 0.0)}
UNPUBLISHED = ('vent_1',)

#: (type as reported, DARPA's type, the artifact aimed at (None: none), offset from it or
#: the position (m), seconds after the robot first came within 3 m of it (or the time))
REPORTS = (
    ('Survivor', 'survivor', 'rescue_randy_1', (-4.7, 0.9, 0.3), 2.0),
    ('backpack', 'backpack', 'backpack_1', (0.5, -0.3, 0.2), 2.0),
    ('cube', 'cube', 'cube_1', (0.3, 0.2, -0.1), 2.0),
    ('gas', 'gas', 'gas_1', (5.5, 1.0, 0.0), 1.0),
    ('gas', 'gas', 'gas_1', (1.0, -0.5, -0.3), 3.0),
    ('radio', 'radio', None, (34.0, 0.0, 1.0), 23.0),
    ('rope', 'rope', 'rope_1', (0.8, 0.4, 0.1), 2.0),
    ('rope', 'rope', 'rope_1', (-0.6, 0.2, 0.0), 4.0),
    ('Helmet', 'helmet', 'helmet_1', (0.0, 0.0, 0.3), 2.0),
    ('Drill', 'drill', 'drill_1', (1.2, 0.8, 0.3), 2.0),
    ('Fire Extinguisher', 'fire_extinguisher', 'extinguisher_1', (0.4, 0.3, 0.2), 2.0),
    ('Cell Phone', 'cell_phone', 'phone_1', (-0.5, 0.2, -0.1), 2.0),
    ('vent', 'vent', 'vent_1', (0.4, 0.3, -0.2), 1.0),
    ('backpack', 'backpack', 'backpack_2', (0.6, -0.5, 0.1), 1.5),
)


def _ns(t_s):
    """Run seconds (a multiple of 0.1 s) -> ROS time (ns), exactly."""
    return T0_NS + int(round(t_s * 10)) * 100000000


class ChallengeRun:
    """The run, made in memory (`write` writes it)."""

    def __init__(self):
        self.name = NAME
        self.tunnel = tunnel.Tunnel(list(DRIFTS), floor=tunnel.flat_floor, seed=SEED)
        self.survey = tunnel_cloud.surface_points(self.tunnel, SURVEY_SPACING)
        self.path_t, self.path = self._path()
        self.artifacts = {name: (kind, listed, np.array(p, dtype=float))
                          for name, kind, listed, p in ARTIFACTS}
        self.reports = self._reports()
        self.maps = self._maps()

    # ---------------------------------------------------------------- the robot
    def _path(self):
        """(times (s), positions (N, 3)) every PATH_STEP_S along WAYPOINTS at SPEED."""
        times, points, t = [], [], 0
        for (ax, ay), (bx, by) in zip(WAYPOINTS[:-1], WAYPOINTS[1:]):
            length = abs(bx - ax) + abs(by - ay)      # the legs are axis-aligned
            steps = int(round(length / (SPEED * PATH_STEP_S)))
            for k in range(steps):
                f = k / steps
                points.append((ax + (bx - ax) * f, ay + (by - ay) * f, SENSOR_Z))
                times.append(t * PATH_STEP_S)
                t += 1
        points.append((WAYPOINTS[-1][0], WAYPOINTS[-1][1], SENSOR_Z))
        times.append(t * PATH_STEP_S)
        return np.array(times), np.array(points)

    def duration_s(self):
        return float(self.path_t[-1])

    def first_near(self, xy, within=3.0):
        """The first path time (s) within `within` m of `xy` in the plane."""
        d2 = (self.path[:, 0] - xy[0]) ** 2 + (self.path[:, 1] - xy[1]) ** 2
        return float(self.path_t[np.flatnonzero(d2 <= within * within)[0]])

    # ---------------------------------------------------------------- DARPA's scorer
    def _reports(self):
        """Every report with DARPA's verdict, in time order (DARPA's rule on its survey)."""
        planned = []
        for reported, kind, target, offset, delay in REPORTS:
            if target is None:
                t, p = delay, np.array(offset, dtype=float)
            else:
                p0 = self.artifacts[target][2]
                t = self.first_near(p0) + delay
                p = p0 + np.array(offset, dtype=float)
            planned.append((round(t, 1), reported, kind, target, p))
        planned.sort(key=lambda r: r[0])
        found, total, out = set(), 0, []
        for t, reported, kind, target, p in planned:
            best, best_d = '', float('inf')
            for name, (k, _, q) in self.artifacts.items():
                if k == kind:
                    d = portable.norm(p - q)
                    if d < best_d:
                        best, best_d = name, d
            points = 1 if best_d < 5.0 and best not in found else 0
            if points:
                found.add(best)
            total += points
            out.append({'time_s': t, 'stamp_ns': _ns(t), 'reported_type': reported,
                        'darpa_type': kind, 'aimed_at': target,
                        'position': [float(c) for c in p],
                        'closest_artifact_name': best,
                        'distance': -1.0 if best == '' else float(best_d),
                        'points_scored': points, 'total_score': total})
        return out

    def published(self):
        """DARPA's published artifact list: [(its type name, position)] in its order."""
        out = []
        for name, kind, listed, p in ARTIFACTS:
            if name in UNPUBLISHED:
                continue
            q = np.array(p, dtype=float) + np.array(RESURVEYED.get(name, (0.0, 0.0, 0.0)))
            out.append((listed, np.round(q, 3), name))
        return out

    # ---------------------------------------------------------------- the map
    def _maps(self):
        """[(stamp_ns, points (N, 3) darpa, surveyed points in it, ghosts)]: partial map
        updates every MAP_PERIOD_S."""
        rng = np.random.RandomState(SEED + 11)
        sent = np.zeros(len(self.survey), dtype=bool)
        every = int(round(MAP_PERIOD_S / PATH_STEP_S))
        out = []
        n = len(self.path_t)
        for start in range(0, n - 1, every):
            window = self.path[start:min(start + every + 1, n)]
            near = np.zeros(len(self.survey), dtype=bool)
            for p in window[::5]:
                d2 = ((self.survey[:, 0] - p[0]) ** 2 + (self.survey[:, 1] - p[1]) ** 2
                      + (self.survey[:, 2] - p[2]) ** 2)
                near |= d2 <= MAP_RADIUS * MAP_RADIUS
            new = near & ~sent
            sent |= new
            surveyed = self.survey[new] + portable.standard_normal(rng, (int(new.sum()), 3)) * MAP_NOISE
            ghosts = window[rng.randint(0, len(window), GHOSTS)] + rng.uniform(-0.5, 0.5, (GHOSTS, 3))
            ghosts[:, 2] += GHOST_LIFT
            stamp = _ns(float(self.path_t[min(start + every, n - 1)]))
            out.append((stamp, np.vstack([surveyed, ghosts]), int(new.sum()), GHOSTS))
        return out

    # ---------------------------------------------------------------- files
    def artifacts_csv(self):
        """map_analysis's artifacts.csv layout: `type x y z`, tabs and spaces mixed."""
        lines = []
        for i, (listed, q, _) in enumerate(self.published()):
            sep = '\t' if i % 2 else ' ' * max(1, 8 - len(listed))
            lines.append('%s%s%s\t%s\t%s' % (listed, sep, *('%.3f' % c for c in q)))
        return '\n'.join(lines) + '\n'

    def reports_csv(self):
        lines = ['time,type,x,y,z']
        for r in self.reports:
            lines.append('%d.%09d,%s,%s' % (r['stamp_ns'] // 1000000000, r['stamp_ns'] % 1000000000,
                                            r['reported_type'],
                                            ','.join(repr(c) for c in r['position'])))
        return '\n'.join(lines) + '\n'

    def truth(self):
        return {
            'generator': GENERATOR, 'name': NAME, 't0_ns': T0_NS,
            'bag': NAME + '.bag', 'reports_topic': REPORTS_TOPIC,
            'message_type': darpa_reports.MESSAGE_TYPE, 'cloud_topic': CLOUD_TOPIC,
            'cloud_frame': CLOUD_FRAME, 'duration_s': self.duration_s(),
            'artifacts': [{'model': name, 'type': kind, 'listed_as': listed,
                           'position': list(p), 'published': name not in UNPUBLISHED,
                           'resurveyed_by': list(RESURVEYED.get(name, (0.0, 0.0, 0.0)))}
                          for name, kind, listed, p in ARTIFACTS],
            'reports': self.reports,
            # the reports whose verdict against the published list must differ from DARPA's
            'disagreeing': [i for i, r in enumerate(self.reports)
                            if r['aimed_at'] in RESURVEYED or r['aimed_at'] in UNPUBLISHED],
            'map': {'period_s': MAP_PERIOD_S, 'radius_m': MAP_RADIUS, 'noise_m': MAP_NOISE,
                    'ghosts_per_message': GHOSTS, 'ghost_lift_m': GHOST_LIFT,
                    'messages': len(self.maps),
                    'points': int(sum(len(m[1]) for m in self.maps)),
                    'surveyed_points_sent': int(sum(m[2] for m in self.maps))},
            'survey_points': int(len(self.survey)), 'survey_spacing_m': SURVEY_SPACING,
        }

    def text_files(self):
        """(key, file name, text) of every text file (committed, beside the bag)."""
        return [('artifacts_csv', NAME + '_artifacts.csv', self.artifacts_csv()),
                ('reports_csv', NAME + '_reports.csv', self.reports_csv()),
                ('truth', NAME + '.truth.json', json.dumps(self.truth(), indent=1) + '\n')]

    def report_messages(self):
        """(stamp_ns, bytes) of every report, DARPA's scoring message in ROS 1
        serialization, and (definition, md5sum) of its type."""
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore
        name = 'subt_ros/msg/ArtifactReport'
        store = get_typestore(Stores.EMPTY)
        store.register(get_types_from_msg(darpa_reports.ARTIFACT_REPORT_DEFINITION, name))
        Msg, Time, Point = (store.types[t] for t in (name, 'builtin_interfaces/msg/Time',
                                                     'geometry_msgs/msg/Point'))
        out = []
        for r in self.reports:
            msg = Msg(timestamp=Time(sec=r['stamp_ns'] // 1000000000,
                                     nanosec=r['stamp_ns'] % 1000000000),
                      reported_artifact_type=r['reported_type'],
                      reported_artifact_position=Point(*r['position']),
                      closest_artifact_name=r['closest_artifact_name'],
                      distance=r['distance'], points_scored=r['points_scored'],
                      total_score=r['total_score'])
            out.append((r['stamp_ns'], bytes(store.serialize_ros1(msg, name))))
        md5 = store.generate_msgdef(name, ros_version=1)[1]
        return out, (darpa_reports.ARTIFACT_REPORT_DEFINITION, md5)

    def write_bag(self, path, **options):
        reports, (definition, md5) = self.report_messages()
        header = {'callerid': '/darpa_scorer', 'topic': REPORTS_TOPIC, 'latching': '0',
                  'type': darpa_reports.MESSAGE_TYPE, 'md5sum': md5,
                  'message_definition': definition}
        messages = [(s, 0, i) for i, (s, _) in enumerate(reports)] + \
            [(s, 1, i) for i, (s, _, _, _) in enumerate(self.maps)]
        f32 = ros1_messages.FLOAT32
        with bagwriting.writing_bag(path, **options) as bag:
            for stamp, kind, i in sorted(messages):
                if kind == 0:
                    bag.write(REPORTS_TOPIC, ros1_messages.Ros1Message(
                        darpa_reports.MESSAGE_TYPE, md5, definition, reports[i][1]),
                        stamp, connection_header=header)
                else:
                    points = np.ascontiguousarray(np.asarray(self.maps[i][1], dtype='<f4')
                                                  .reshape(-1, 3))
                    bag.write(CLOUD_TOPIC, ros1_messages.point_cloud2(
                        stamp, CLOUD_FRAME, 1, len(points),
                        [('x', 0, f32, 1), ('y', 4, f32, 1), ('z', 8, f32, 1)],
                        12, 12 * len(points), points.tobytes()), stamp)

    def write(self, out_dir, bag_only=False):
        """The bag and the survey cloud, and unless `bag_only` the text files."""
        from ..core.cloud import Cloud
        from ..maps.cloud_io import write_point_cloud
        paths = bagwriting.write_run(self, out_dir, bag_only=bag_only)
        paths['survey'] = os.path.join(out_dir, NAME + '_survey.pcd')
        write_point_cloud(paths['survey'], Cloud(self.survey, 'darpa'), data='binary_compressed')
        return paths


def generate(out_dir, bag_only=False):
    """Make the run and write it to out_dir; returns (ChallengeRun, paths)."""
    run = ChallengeRun()
    return run, run.write(out_dir, bag_only=bag_only)
