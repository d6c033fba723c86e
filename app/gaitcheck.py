"""Is a gait walkable by the NAO's legs? A kinematic dry run before a gait change is applied.

Rule. ``GaitParams`` validation only bounds each parameter; whether the legs can follow the
pattern depends on the combination: the COM height the world holds (``walk_height``, 0.26 m
by default) against the step lengths ℓx, ℓy, the turn stance and θmax, the swing height and the
COM excursion of the pendulum (T_C = sqrt(z_G/g) against T_st; α, β shape the ZMP). A leg fails
when the hip-ankle distance leaves [|l1 − l2|, l1 + l2] = [0.0029, 0.2029] m or a joint limit is
passed (sim/robot/kinematics.py ``leg_ik``). The session's walks are chains of requests at the
gait limits (planner/decompose.py: full steps, side steps, turns of up to θmax, arcs), so the dry
run walks such a chain through the same engine and the same kinematic world (``World.tick``:
``solve_posture`` + leg IK, no physics):

    Translate(2 ℓx) → Translate(0, 2 ℓy) → Rotate(2 θmax) → Translate(2 ℓx, −ℓy, turn=θmax) →
    Translate(−ℓx) → stop,

handed over as one chain (each request re-enters at the previous one's primitive boundary, as
the session's chains do). Before it, from the same stance, one request alone:
Translate(``SINGLE_STEPS`` ℓx), as the session walks a one-segment plan or a manual move (the
paper's translation pattern, whose first foothold is a full ℓx ahead where a chain's is ℓx/2).
A long straight walk reaches leg limits that the chain's short walks do not: a seeded search
of 300 random slider combinations found gaits whose chain passes and whose 10-step walk ends
at the ankle-pitch limit (walk heights 0.225–0.234 m), e.g. T_st 0.241 s, ℓx 0.118 m,
z_G 0.269 m at 0.233 m; and before the first primitive was lengthened where its ZMP would
leave the sole (sim/gait/translation.py), T_st 0.17 s with ℓx 0.12 m passed the chain and
could not start a lone walk (hip–ankle 0.2040 m of the leg's 0.2029 m). Ten steps reach a
start's peak demand (it lies within the first three steps).
The first ``RobotError`` (unreachable foot pose) or ``GaitError`` (infeasible step) is the
refusal, in words; None means walkable. Checked numerically: the
defaults and the paper's gait pass; the sliders' 5-point and random sweeps
(tests/test_gait_check.py) either pass the dry run and then walk a session, or are refused and
leave the previous gait walking.

Cost: about 20–26 steps, 300–700 kinematic ticks (measured 0.16–0.18 s for the shipped
presets); results are cached per ``GaitParams`` (a frozen, hashable value).
"""

from __future__ import annotations

from functools import lru_cache

from sim.gait import GaitError, GaitParams, Rotate, Translate, WalkEngine
from sim.gait.requestlog import RequestStatus
from sim.physics.errors import PhysicsError
from sim.physics.world import Mode, World, standing_sample
from sim.robot.errors import RobotError

#: Simulated time after which a dry run that has not come to a stand counts as failed [s].
DRY_RUN_LIMIT = 60.0
#: Full steps of the single straight walk the dry run starts with (module docstring).
SINGLE_STEPS = 10


def dry_run_chain(p: GaitParams) -> list:
    """The requests of the dry run for gait ``p`` (module docstring)."""
    return [
        Translate(2.0 * p.max_step_x),
        Translate(0.0, 2.0 * p.max_step_y),
        Rotate(2.0 * p.max_step_turn),
        Translate(2.0 * p.max_step_x, -p.max_step_y, turn=p.max_step_turn),
        Translate(-p.max_step_x),
    ]


@lru_cache(maxsize=256)
def gait_refusal(params: GaitParams) -> str | None:
    """Why the NAO cannot walk ``params`` (the dry run's first error, in words), or None."""
    try:  # the world stands the robot up at the gait's walk height: it may not reach it
        world = World(params, mode=Mode.KINEMATIC)
    except RobotError as e:
        return f"standing at walk height {params.walk_height:.3f} m: {type(e).__name__}: {e}"
    except PhysicsError as e:  # the world ticks in whole physics steps (sample_time)
        return str(e)
    try:
        pose = (0.0, 0.0, 0.0)
        world.reset(pose, standing_sample(pose, params))
        engine = WalkEngine(params, pose=pose)
        single = Translate(SINGLE_STEPS * params.max_step_x)
        for chain in ([single], dry_run_chain(params)):
            refusal = _dry_run(engine, world, chain, params.sample_time)
            if refusal is not None:
                return refusal
        return None
    finally:
        world.close()


def _dry_run(engine: WalkEngine, world: World, chain: list, sample_time: float) -> str | None:
    """Walk ``chain`` (one request, or a request and its followers) until the engine stands;
    the first failure in words, or None."""
    first = None
    try:
        first = engine.request(chain[0])
        for req in chain[1:]:
            engine.follow(req)
        for _ in range(int(DRY_RUN_LIMIT / sample_time)):
            world.tick(engine.step())
            if engine.is_standing:
                break
        else:
            return f"the dry run did not come to a stand within {DRY_RUN_LIMIT:.0f} s"
        for rid, rec in engine.request_log.items():
            if rid >= first and rec.status == RequestStatus.FAILED:
                what = repr(chain[rid - first])
                return f"{what} failed in the dry run: {rec.message}"
    except (RobotError, GaitError) as e:
        alone = f" (walking {chain[0]!r} alone)" if len(chain) == 1 else ""
        return f"{type(e).__name__}: {e}{alone}"
    return None
