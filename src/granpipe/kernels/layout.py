"""Array layouts shared by every kernel and by :mod:`granpipe.simulate`.

A kernel takes four things: the flags (one int, a bit per effect and
recording), the scene's scalars (``params``), the state it advances
(:class:`KernelState`) and the buffers it records into (:class:`Recordings`),
both named tuples of arrays. These integer constants name the arrays'
columns (numba folds module-level integers into the compiled code).

Dimension legend
----------------
N   grains, left to right, i = 0..N-1
C   contacts, c = 0..N: c = 0 is the left wall with grain 0, c = i (1..N-1)
    the pair (i-1, i), c = N grain N-1 with the right wall
W   walls, w = 0 (left), 1 (right)
P   periods of the run
E   recorded contact episodes;  K  recorded wall-force peaks (impacts)
S   trajectory samples
"""

from collections import namedtuple

KernelState = namedtuple("KernelState", ["x", "v", "a", "contacts", "detectors", "scalars", "counters"])
"""Everything an integrator carries from one period to the next; a run that
continues from it at a period boundary is bit-identical to one that never
stopped (nothing else survives a period boundary: see the kernels' notes and
tests/test_kernel_state.py). The state's time is scalars[KS_TIME] (event) or
counters[SC_STEP] dt (verlet).

==========  ===============  =================================================
x, v, a     float64[N]       positions [m], velocities [m/s], accelerations
                             [m/s^2]
contacts    float64[C, NCS]  phase and episode so far of each contact
detectors   float64[W, NPS]  the wall-force peak detectors
scalars     float64[NKS]     time, next sample time, the trapezoids' last values
counters    int64[NSC]       steps, events, current trajectory window (an
                             index into Recordings.windows)
==========  ===============  =================================================
"""

Recordings = namedtuple("Recordings", ["per_period", "episodes", "peaks", "trajectory", "windows",
                                       "counts", "fault"])
"""Where a kernel records, and what it reports.

==========  ===============  =================================================
per_period  float64[P, NPA]  per-period integrals, indexed by the absolute period
episodes    float64[E, NEP]  contact episodes
peaks       float64[K, NPK]  wall-force peaks (impacts)
trajectory  float64[S, 2N+5] samples (:func:`trajectory_columns`)
windows     float64[w, 2]    [start, end) times [s] of the trajectory windows
counts      int64[NRC]       rows filled in each buffer; status and fault index
fault       float64[NFT]     time and value of a fault
==========  ===============  =================================================
"""

# flags: int, one bit each, bit i for field i of kernels.chain.Flags (simulate.flag_bits);
# an effect or recording that is off costs nothing
F_DISSIPATION = 1
F_WALL_MOTION = 2
F_GRAVITY = 4
F_ENERGY = 8             # per-period energy integrals
F_IMPACTS = 16
F_EPISODES = 32
F_TRAJECTORY = 64

# params: float64[NPARAM], scene-derived scalars [SI]
P_MASS = 0
P_RADIUS = 1
P_K_GRAIN = 2
P_K_WALL = 3
P_ETA_SEP = 4
P_RELOAD_SPEED = 5
P_AMPLITUDE = 6
P_OMEGA = 7
P_X_LEFT0 = 8
P_X_RIGHT0 = 9
P_DT = 10
P_GRAVITY = 11
P_OVERLAP_LIMIT = 12
P_FREQUENCY = 13
P_DROP_RATIO = 14
P_TRAJ_INTERVAL = 15
P_RECORD_FROM = 16       # time [s] before which episodes, peaks, samples are not recorded
P_CONTACT_STEPS = 17     # event integrator: steps per closed-form contact duration
P_END_TIME = 18          # the run ends here [s] (periods / f unless integration.duration_s)
P_CLOSED_FORM = 19       # event integrator: 1 to resolve isolated grain pairs in closed form
P_SWITCH = 20            # eta switch rule: SWITCH_HYSTERESIS or SWITCH_RAMP (contact.switch)
P_SWITCH_WIDTH = 21      # ramp: width w [m/s] of the overlap-rate band of eta (0: exact sign switch)
P_STALL_MOVES = 22       # event integrator: moves in a row that leave the time unchanged before it stops
NPARAM = 23

# eta switch rules (params[P_SWITCH])
SWITCH_HYSTERESIS = 0
SWITCH_RAMP = 1

# contact state: float64[C, NCS]
CS_PHASE = 0             # 0 open (no overlap), 1 compression, 2 separation, 3 ramp band
CS_START = 1             # [s]
CS_ENTRY_SPEED = 2       # overlap rate at start [m/s]
CS_PEAK_FORCE = 3        # [N]
CS_PEAK_TIME = 4         # [s]
CS_MAX_OVERLAP = 5       # [m]
NCS = 6

PHASE_OPEN = 0
PHASE_COMPRESSION = 1
PHASE_SEPARATION = 2
PHASE_BAND = 3           # event integrator, ramp switch: overlap rate inside the band, eta(rate)

# episodes: float64[E, NEP]
EP_CONTACT = 0
EP_START = 1
EP_END = 2
EP_PEAK_FORCE = 3
EP_PEAK_TIME = 4
EP_ENTRY_SPEED = 5       # approach speed at start [m/s], > 0
EP_EXIT_SPEED = 6        # separation speed at end [m/s], > 0
EP_MAX_OVERLAP = 7
NEP = 8

# wall-force peak detector state: float64[W, NPS]
PS_TRACKING = 0          # 1 while following a rising force towards a candidate peak
PS_CAND_FORCE = 1
PS_CAND_TIME = 2
PS_VALLEY = 3
NPS = 4

# peaks (impacts): float64[K, NPK]
PK_WALL = 0
PK_TIME = 1
PK_FORCE = 2
NPK = 3

# per-period accumulators: float64[P, NPA]; integrals over the period
PA_ENERGY_START = 0      # kinetic + elastic energy at the period's start [J]
PA_KINETIC_INT = 1       # integral of kinetic energy dt [J s]
PA_ELASTIC_INT = 2       # integral of elastic energy dt [J s]
PA_WORK_LEFT = 3         # work done by the left wall on the chain [J]
PA_WORK_RIGHT = 4        # work done by the right wall [J]
PA_DISSIPATED = 5        # energy dissipated in contacts [J]
PA_DURATION = 6          # integrated time [s] (T up to the step grid)
PA_GRAVITY_WORK = 7      # work done by gravity on the chain [J] (with F_GRAVITY)
NPA = 8

# KernelState.scalars: float64[NKS]
KS_KINETIC = 0           # instantaneous values at the current step, for trapezoids
KS_ELASTIC = 1
KS_POWER_LEFT = 2
KS_POWER_RIGHT = 3
KS_DISSIPATION = 4
KS_NEXT_SAMPLE = 5       # time of the next trajectory sample [s]
KS_TIME = 6              # current time [s] (event integrator)
NKS = 8

# KernelState.counters: int64[NSC]
SC_STEP = 0              # steps taken (verlet: the current step; event: numerical steps)
SC_EVENTS = 1            # contact events (event integrator)
SC_WINDOW = 2            # current trajectory window
NSC = 3

# Recordings.counts: int64[NRC]
RC_EPISODES = 0          # rows filled
RC_PEAKS = 1
RC_SAMPLES = 2
RC_STATUS = 3            # OK or the fault that stopped the run
RC_FAULT_INDEX = 4       # grain or contact index of a fault (NO_PROGRESS: the period)
RC_DROP_WHEN_FULL = 5    # 1: a full episode or impact buffer counts what it cannot keep (memory limit reached)
RC_EPISODES_DROPPED = 6  # episodes not kept
RC_PEAKS_DROPPED = 7     # impacts not kept
NRC = 8

# Recordings.fault: float64[NFT]
FT_TIME = 0
FT_VALUE = 1
FT_FIRST_EPISODE_DROPPED = 2   # time [s] of the first episode not kept
FT_FIRST_PEAK_DROPPED = 3      # time [s] of the first impact not kept
NFT = 4

# status codes
OK = 0
EPISODES_FULL = 1
IMPACTS_FULL = 2
TRAJECTORY_FULL = 3
OVERLAP_TOO_LARGE = 4
ORDER_VIOLATED = 5
NOT_FINITE = 6
OUTSIDE_TUBE = 7
NO_PROGRESS = 8          # event integrator: P_STALL_MOVES moves in a row left the time unchanged


def trajectory_columns(n_grains: int) -> int:
    """time, x[N], v[N], left wall, right wall, left force, right force."""
    return 2 * n_grains + 5
