"""Open-loop gait search: tune the oscillator prior of ``action_mode="cpg_residual"`` with CMA-ES.

PPO only learns residuals around the oscillator's reference gait, so a prior that already
moves forward without rolling over makes the remaining learning problem much easier. The
hand-set shape of ``envs.cpg`` barely moves the model (0.01 m/s on the board). This module
searches the Fourier gait of ``envs.cpg.FourierGait`` (3 coefficients for each of the 7 joint
types, plus stride frequency and duty factor: 23 numbers) for the fastest open-loop gait that
survives exploration noise:

    fitness = mean over episodes of  x_CoM(t_end) / T  -  flip_penalty * (1 - t_end / T)
              -  lateral_penalty * |y_CoM(t_end)| / T        (m/s; t_end = T unless it flipped)
              -  diagonal_penalty * max(0, DIAGONAL_MARGIN - (LF|RH - RF|RH))

the last term (off by default) asks for the diagonal coordination ``terrainrun evaluate`` checks:
LF|RH and RF|RH are the fractions of right-hind stance during which the left and the right fore
foot are in stance (``training.gait_events``); a gait with no right-hind stance pays the full
``DIAGONAL_MARGIN + 1``. Speed alone found a granular prior whose fore feet are not diagonal.

each episode run with Gaussian residual actions (std ``action_noise_std``, the scale PPO
explores with) on randomized individuals (Table 1), with fixed seeds so the objective is
deterministic. All speeds in m/s, lengths in m, angles in rad.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from terrainrun.common import GRAVITY_M_PER_S2
from terrainrun.envs import cpg
from terrainrun.model import builder
from terrainrun.model import constants as C
from terrainrun.training.gait_events import FORCE_THRESHOLD_BW

FREQ_BOUNDS_HZ = (4.0, 12.0)
DUTY_BOUNDS = (0.3, 0.7)
AMPLITUDE_SHARE = 0.7      # |a|, |b| <= this share of the joint's half range
DIAGONAL_MARGIN = 0.2      # LF|RH must exceed RF|RH by this much (stance fractions) to pay nothing


def _joint_limits(joint: str) -> tuple[float, float]:
    return builder.JOINT_RANGE[joint]


def decode(x: np.ndarray) -> dict:
    """Normalized vector in [-1, 1]^23 -> gait mapping (rad, Hz)."""
    x = np.clip(np.asarray(x, float), -1.0, 1.0)
    joints = {}
    for i, j in enumerate(cpg.GAIT_JOINTS):
        lo, hi = _joint_limits(j)
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        c, a, b = x[3 * i: 3 * i + 3]
        joints[j] = [mid + c * half, AMPLITUDE_SHARE * half * a, AMPLITUDE_SHARE * half * b]
    f_lo, f_hi = FREQ_BOUNDS_HZ
    d_lo, d_hi = DUTY_BOUNDS
    return {"frequency_Hz": f_lo + (x[-2] + 1) / 2 * (f_hi - f_lo),
            "duty_factor": d_lo + (x[-1] + 1) / 2 * (d_hi - d_lo), "joints": joints}


def encode(gait: dict) -> np.ndarray:
    """Inverse of ``decode`` (clipped to the bounds)."""
    x = []
    for j in cpg.GAIT_JOINTS:
        lo, hi = _joint_limits(j)
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        c, a, b = gait["joints"][j][:3]   # gait search tunes the first harmonic only
        x += [(c - mid) / half, a / (AMPLITUDE_SHARE * half), b / (AMPLITUDE_SHARE * half)]
    f_lo, f_hi = FREQ_BOUNDS_HZ
    d_lo, d_hi = DUTY_BOUNDS
    x += [2 * (gait["frequency_Hz"] - f_lo) / (f_hi - f_lo) - 1, 2 * (gait["duty_factor"] - d_lo) / (d_hi - d_lo) - 1]
    return np.clip(np.array(x), -1.0, 1.0)


def handset_as_fourier(duty_factor: float = 0.45, frequency_Hz: float = 7.5) -> dict:
    """Least-squares first-harmonic fit (in psi) of the hand-set reference: the search's start."""
    psi = np.linspace(0, 2 * math.pi, 256, endpoint=False)
    basis = np.stack([np.ones_like(psi), np.cos(psi), np.sin(psi)], axis=1)
    joints = {}
    for j in cpg.GAIT_JOINTS:
        # sample the hand-set target of the right-side joint over its own limb's psi
        offset = cpg.LIMB_PHASE_OFFSET_RAD[("hind" if j in C.HIND_ACTUATED else "fore", "R")]
        vals = []
        for p in psi:
            # invert stance_phase: phase fraction giving psi for the right limb of this pair
            frac = (p / math.pi * duty_factor if p < math.pi
                    else duty_factor + (p - math.pi) / math.pi * (1 - duty_factor))
            vals.append(cpg.reference_targets(2 * math.pi * frac - offset, duty_factor)[C.joint(j, "R")])
        joints[j] = np.linalg.lstsq(basis, np.array(vals), rcond=None)[0].tolist()
    return {"frequency_Hz": frequency_Hz, "duty_factor": duty_factor, "joints": joints}


@dataclass
class GaitScore:
    fitness: float                 # m/s (see module docstring)
    speed_m_per_s: float           # mean CoM forward speed until the episode ended
    flips: int
    lateral_m: float               # mean |y_CoM| at the end
    positive_work_J_per_s: float   # mean positive actuator power, W
    episodes: list = field(default_factory=list)
    diagonal_deficit: float = 0.0  # mean max(0, DIAGONAL_MARGIN - (LF|RH - RF|RH)), stance fractions


# The search's residual noise acts through the prior's residual scale and frequency range: the
# presets were searched with 0.5 x each joint's half range and +-30% (fitness is speed, not reward)
SEARCH_ENV_KWARGS = {"residual_scale": 0.5, "cpg_frequency_range": 0.3}


def evaluate_gait(gait: dict, terrain: str, seeds=(0, 1, 2), duration_s: float = 2.0,
                  action_noise_std: float = 0.2, flip_penalty_m_per_s: float = 1.0,
                  lateral_penalty: float = 0.5, diagonal_penalty_m_per_s: float = 0.0,
                  env_kwargs: dict | None = None) -> GaitScore:
    """Run the open-loop gait (plus residual noise) for ``duration_s`` on each seed."""
    from terrainrun.envs.lizard import LizardEnv
    from terrainrun.training.gait_events import gait_check, step_log
    kw = dict(SEARCH_ENV_KWARGS, terrain=terrain, randomize_morphology=True, cpg_gait=gait)
    kw.update(env_kwargs or {})
    env = LizardEnv(**kw)
    fits, speeds, flips, lats, powers, eps, deficits = [], [], [], [], [], [], []
    n_steps = int(round(duration_s / env.dt))
    for seed in seeds:
        rng = np.random.default_rng(10_000 + seed)
        env.reset(seed=int(seed))
        com0 = env.sim.com().copy()
        work0 = float(env.sim.ledger[0]["muscle_positive_J"].sum())
        flipped, t_end = False, duration_s
        steps = []
        for k in range(n_steps):
            a = np.zeros(env.action_space.shape)
            a[:-1] = rng.normal(0.0, action_noise_std, env.action_space.shape[0] - 1)
            _, _, term, _, info = env.step(a)
            if diagonal_penalty_m_per_s:
                steps.append(step_log(info, env.sim.fore_foot_forces_N()))
            if term:
                flipped, t_end = bool(info.get("flipped", True)), (k + 1) * env.dt
                break
        com = env.sim.com()
        dx, dy = float(com[0] - com0[0]), float(com[1] - com0[1])
        power = (float(env.sim.ledger[0]["muscle_positive_J"].sum()) - work0) / t_end
        fit = dx / duration_s - lateral_penalty * abs(dy) / duration_s
        if t_end < duration_s:
            fit -= flip_penalty_m_per_s * (1.0 - t_end / duration_s)
        deficit = 0.0
        if diagonal_penalty_m_per_s:
            g = gait_check(env.dt, steps)
            diag, lat = g["diagonal_overlap"], g["lateral_overlap"]
            deficit = DIAGONAL_MARGIN + 1.0 if diag is None else max(0.0, DIAGONAL_MARGIN - (diag - lat))
            fit -= diagonal_penalty_m_per_s * deficit
        deficits.append(deficit)
        fits.append(fit)
        speeds.append(dx / t_end)
        flips.append(int(t_end < duration_s))
        lats.append(abs(dy))
        powers.append(power)
        eps.append({"seed": int(seed), "t_end_s": t_end, "dx_m": dx, "dy_m": dy, "flipped": flipped,
                    "diagonal_deficit": deficit})
    env.close()
    return GaitScore(float(np.mean(fits)), float(np.mean(speeds)), int(sum(flips)),
                     float(np.mean(lats)), float(np.mean(powers)), eps, float(np.mean(deficits)))


def search(terrain: str, generations: int = 40, popsize: int | None = None, sigma0: float = 0.25,
           seed: int = 0, start: dict | None = None, episodes: int = 4, duration_s: float = 2.0,
           action_noise_std: float = 0.2, holdout_seeds=tuple(range(100, 106)), holdout_every: int = 10,
           log=print, env_kwargs: dict | None = None, diagonal_penalty_m_per_s: float = 0.0) -> dict:
    """CMA-ES over ``decode``'s 23 numbers.

    Each generation draws ``episodes`` fresh individuals (seeds), shared by all its candidates
    (common random numbers), half run without and half with residual noise: a gait tuned on a
    fixed set of individuals and noise draws overfits them (a first version did: 0.75 m/s on its
    own 3 seeds, 0.13 m/s on new ones). Every ``holdout_every`` generations, and at the end, the
    CMA mean is scored on held-out individuals, noise-free and noisy; the result is the best
    held-out gait (the start included), so it is never worse than the start on that set.
    Returns the gait (with its held-out score) and one history row per generation."""
    import cma
    x0 = encode(start or handset_as_fourier())
    opts = {"bounds": [-1.0, 1.0], "seed": seed + 1, "verbose": -9, "maxiter": generations}
    if popsize:
        opts["popsize"] = popsize
    es = cma.CMAEvolutionStrategy(x0, sigma0, opts)
    history = []
    t0 = time.time()
    if not diagonal_penalty_m_per_s >= 0:
        raise ValueError(f"diagonal_penalty_m_per_s has value {diagonal_penalty_m_per_s!r}; allowed: >= 0 (m/s)")
    kw = dict(duration_s=duration_s, env_kwargs=env_kwargs, diagonal_penalty_m_per_s=diagonal_penalty_m_per_s)

    def holdout(x):
        quiet = evaluate_gait(decode(x), terrain, seeds=holdout_seeds, action_noise_std=0.0, **kw)
        noisy = evaluate_gait(decode(x), terrain, seeds=holdout_seeds, action_noise_std=action_noise_std, **kw)
        return 0.5 * (quiet.fitness + noisy.fitness), quiet, noisy

    fit0, q0, n0 = holdout(x0)
    best = (fit0, np.array(x0), q0, n0, 0)
    log(f"start: held-out fitness {fit0:+.3f} (v {q0.speed_m_per_s:.3f} m/s quiet,"
        f" {n0.speed_m_per_s:.3f} noisy; flips {q0.flips + n0.flips})")
    rng = np.random.default_rng(seed)
    while not es.stop():
        gen = len(history) + 1
        seeds = tuple(int(s) for s in rng.integers(1000, 10**9, episodes))
        half = max(1, episodes // 2)
        xs = es.ask()
        scores = []
        for x in xs:
            g = decode(x)
            quiet = evaluate_gait(g, terrain, seeds=seeds[:half], action_noise_std=0.0, **kw)
            noisy = (evaluate_gait(g, terrain, seeds=seeds[half:], action_noise_std=action_noise_std, **kw)
                     if episodes > half else quiet)
            scores.append((0.5 * (quiet.fitness + noisy.fitness), quiet, noisy))
        es.tell(xs, [-s[0] for s in scores])
        i = int(np.argmax([s[0] for s in scores]))
        row = {"generation": gen, "wall_s": time.time() - t0, "gen_best_fitness": scores[i][0],
               "gen_mean_fitness": float(np.mean([s[0] for s in scores])),
               "gen_best_speed_quiet_m_per_s": scores[i][1].speed_m_per_s,
               "gen_best_speed_noisy_m_per_s": scores[i][2].speed_m_per_s}
        if gen % holdout_every == 0 or es.stop():
            fit, q, n = holdout(es.mean)
            row.update(holdout_fitness=fit, holdout_speed_quiet_m_per_s=q.speed_m_per_s,
                       holdout_speed_noisy_m_per_s=n.speed_m_per_s, holdout_flips=q.flips + n.flips,
                       holdout_diagonal_deficit_quiet=q.diagonal_deficit)
            if fit > best[0]:
                best = (fit, np.array(es.mean), q, n, gen)
        history.append(row)
        msg = (f"gen {gen:3d}  gen best {scores[i][0]:+.3f} (v {scores[i][1].speed_m_per_s:.3f} quiet,"
               f" {scores[i][2].speed_m_per_s:.3f} noisy)")
        if "holdout_fitness" in row:
            msg += (f"  | mean held-out {row['holdout_fitness']:+.3f} (v {row['holdout_speed_quiet_m_per_s']:.3f},"
                    f" {row['holdout_speed_noisy_m_per_s']:.3f}; flips {row['holdout_flips']};"
                    f" diagonal deficit {row['holdout_diagonal_deficit_quiet']:.2f})")
        log(msg + f"  {row['wall_s']:.0f} s")
    fit, x, q, n, gen = best
    gait = decode(x)
    gait["search"] = {"terrain": terrain, "generations": len(history), "popsize": es.popsize,
                      "seed": seed, "episodes_per_candidate": episodes, "duration_s": duration_s,
                      "action_noise_std": action_noise_std, "selected_generation": gen,
                      "holdout_seeds": list(holdout_seeds), "start_holdout_fitness_m_per_s": fit0,
                      "holdout_fitness_m_per_s": fit,
                      "holdout_speed_quiet_m_per_s": q.speed_m_per_s, "holdout_speed_noisy_m_per_s": n.speed_m_per_s,
                      "holdout_flips": q.flips + n.flips,
                      "diagonal_penalty_m_per_s": diagonal_penalty_m_per_s,
                      "start_holdout_diagonal_deficit_quiet": q0.diagonal_deficit,
                      "holdout_diagonal_deficit_quiet": q.diagonal_deficit,
                      "holdout_positive_power_quiet_W": q.positive_work_J_per_s}
    return {"gait": gait, "history": history}


def save_gait(result: dict, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result["gait"], indent=2) + "\n")
    path.with_suffix(".history.json").write_text(json.dumps(result["history"], indent=1) + "\n")
    return path


def plot_history(histories: dict[str, list], out_png: str | Path) -> Path:
    """Generation-best and held-out (CMA mean) fitness and speeds of one or more searches."""
    from terrainrun.common import new_figure, save_figure

    fig, (ax, ax2) = new_figure(2, height_in=3.6)
    for label, hist in histories.items():
        g = [r["generation"] for r in hist]
        ax.plot(g, [r["gen_best_fitness"] for r in hist], alpha=0.5, label=f"{label}: generation best")
        ho = [r for r in hist if "holdout_fitness" in r]
        ax.plot([r["generation"] for r in ho], [r["holdout_fitness"] for r in ho], "o-", label=f"{label}: held-out")
        ax2.plot([r["generation"] for r in ho], [r["holdout_speed_quiet_m_per_s"] for r in ho], "o-",
                 label=f"{label}: noise-free")
        ax2.plot([r["generation"] for r in ho], [r["holdout_speed_noisy_m_per_s"] for r in ho], "s--",
                 label=f"{label}: residual noise")
    ax.set_xlabel("generation")
    ax.set_ylabel("fitness (m/s)")
    ax2.set_xlabel("generation")
    ax2.set_ylabel("held-out open-loop speed (m/s)")
    for a in (ax, ax2):
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    return save_figure(fig, Path(out_png))


# ---------------------------------------------------------------------------------------
# Refinement of the animal prior against the task's own reward (issue: "a CMA-ES refinement may
# tune it only against the same cost as the reward"). The stride frequency and duty factor stay
# the paper's; each joint's first harmonic (c, a, b) may move by at most REFINE_SHARE of the
# joint's half range, so the refined prior stays near the inverse-kinematics one.
REFINE_SHARE = 0.3
# Optionally (``min_clearance_share`` > 0) it must still lift the whole hind foot in swing
# (``animal_gait.swing_clearance_m``, posed kinematically) by at least that share of the start's
# own clearance: a constraint on the search space, not a cost (the reward alone may trade the
# foot's lift for speed on a low, dragging swing, which the animal does not do).
INFEASIBLE_FITNESS = -1.0      # below any reward per step of a running gait (about -0.05..0.1)


def _refined(base: dict, x: np.ndarray) -> dict:
    x = np.clip(np.asarray(x, float), -1.0, 1.0)
    joints = {}
    for i, j in enumerate(cpg.GAIT_JOINTS):
        lo, hi = _joint_limits(j)
        step = REFINE_SHARE * 0.5 * (hi - lo)
        coef = list(base["joints"][j])
        joints[j] = [coef[k] + step * x[3 * i + k] if k < 3 else coef[k] for k in range(len(coef))]
    return {"frequency_Hz": base["frequency_Hz"], "duty_factor": base["duty_factor"], "joints": joints}


def touchdowns_per_cycle(load_bw, phase_rad, threshold_bw: float = FORCE_THRESHOLD_BW) -> float:
    """Touchdowns (the load, body weights, rising above ``threshold_bw``) per oscillator cycle
    (the unwrapped phase's advance, rad, over 2 pi), from per-control-step samples; NaN if the
    phase did not advance."""
    on = np.asarray(load_bw, float) > threshold_bw
    touchdowns = int(np.count_nonzero(on[1:] & ~on[:-1]))
    phase = np.unwrap(np.asarray(phase_rad, float))
    cycles = (phase[-1] - phase[0]) / (2.0 * math.pi) if phase.size else 0.0
    return touchdowns / cycles if cycles > 0 else float("nan")


def _episode(env, seed: int, n_steps: int, action_noise_std: float) -> tuple[float, float]:
    """One open-loop episode: its summed reward (an early end scores 0 after it) and its
    right-hind touchdowns per oscillator cycle."""
    rng = np.random.default_rng(20_000 + seed)
    env.reset(seed=int(seed))
    total, load, phase = 0.0, [], []
    for _ in range(n_steps):
        a = np.zeros(env.action_space.shape)
        a[:-1] = rng.normal(0.0, action_noise_std, env.action_space.shape[0] - 1)
        _, r, term, _, info = env.step(a)
        total += r
        load.append(info["hind_foot_force_N"][0] / (info["mass_kg"] * GRAVITY_M_PER_S2))
        phase.append(info["cpg_phase_rad"])
        if term:
            break
    return total, touchdowns_per_cycle(load, phase)


def reward_fitness(gait: dict, task: dict, seeds, duration_s: float = 2.0, action_noise_std: float = 0.2,
                   terrains=("solid", "granular"), touchdown_penalty: float = 0.0) -> float:
    """Mean reward per control step of the open-loop gait (plus residual noise) on each terrain,
    with the task's keywords (``task``, e.g. ``TASK_KWARGS`` of an id without terrain); an
    episode that ends early scores 0 for its remaining steps. Minus ``touchdown_penalty``
    (reward per step) x the mean over episodes of |right-hind touchdowns per cycle - 1| (a
    second landing in a cycle, or none; an episode whose phase did not advance pays 1)."""
    from terrainrun.envs.lizard import LizardEnv
    total, n, deviations = 0.0, 0, []
    for terrain in terrains:
        env = LizardEnv(**{**task, "terrain": terrain, "cpg_gait": gait, "randomize_morphology": True})
        n_steps = int(round(duration_s / env.dt))
        for seed in seeds:
            reward, rate = _episode(env, seed, n_steps, action_noise_std)
            total += reward
            n += n_steps
            deviations.append(abs(rate - 1.0) if math.isfinite(rate) else 1.0)
        env.close()
    return total / n - touchdown_penalty * float(np.mean(deviations))


def refine(base: dict, task: dict, generations: int = 12, popsize: int = 10, sigma0: float = 0.3,
           seed: int = 0, episodes: int = 2, min_clearance_share: float = 0.0, log=print,
           touchdown_penalty: float = 0.0, duration_s: float = 2.0) -> dict:
    """CMA-ES on ``_refined``'s 21 numbers maximizing ``reward_fitness`` (with its
    ``touchdown_penalty``; fresh individuals per generation, common to its candidates) among the
    gaits that keep ``min_clearance_share`` of the start's swing clearance (0: all); the held-out
    best (the start included) is returned."""
    import cma

    from terrainrun.envs.animal_gait import swing_clearance_m
    if not 0.0 <= min_clearance_share <= 1.0:
        raise ValueError(f"min_clearance_share has value {min_clearance_share!r}; allowed: 0..1")
    min_clearance_m = min_clearance_share * swing_clearance_m(base)

    def fitness(x, seeds, **kw):
        gait = _refined(base, x)
        if min_clearance_share > 0 and swing_clearance_m(gait) < min_clearance_m:
            return INFEASIBLE_FITNESS
        return reward_fitness(gait, task, seeds, duration_s=duration_s, touchdown_penalty=touchdown_penalty, **kw)

    es = cma.CMAEvolutionStrategy(np.zeros(3 * len(cpg.GAIT_JOINTS)), sigma0,
                                  {"bounds": [-1.0, 1.0], "seed": seed + 1, "verbose": -9,
                                   "maxiter": generations, "popsize": popsize})
    holdout = tuple(range(100, 104))

    def held(x):
        return 0.5 * (fitness(x, holdout, action_noise_std=0.0) + fitness(x, holdout))

    best = (held(es.mean), es.mean.copy(), 0)
    start = best[0]
    log(f"start: held-out reward per step {start:+.4f}")
    rng = np.random.default_rng(seed)
    history = []
    t0 = time.time()
    while not es.stop():
        seeds = tuple(int(s) for s in rng.integers(1000, 10**9, episodes))
        xs = es.ask()
        fits = [fitness(x, seeds) for x in xs]
        es.tell(xs, [-f for f in fits])
        gen = len(history) + 1
        h = held(es.mean)
        if h > best[0]:
            best = (h, es.mean.copy(), gen)
        history.append({"generation": gen, "gen_best": max(fits), "gen_mean": float(np.mean(fits)),
                        "holdout": h, "wall_s": time.time() - t0})
        log(f"gen {gen:3d} best {max(fits):+.4f} mean {np.mean(fits):+.4f} held-out {h:+.4f}"
            f"  {time.time() - t0:.0f} s")
    fit, x, gen = best
    gait = _refined(base, x)
    gait["source"] = base.get("source", "") + "; refined by CMA-ES on the task reward (gait_search.refine)"
    gait["refine"] = {"generations": len(history), "popsize": popsize, "seed": seed, "share": REFINE_SHARE,
                      "min_clearance_share": min_clearance_share, "swing_clearance_m": swing_clearance_m(gait),
                      "touchdown_penalty": touchdown_penalty, "duration_s": duration_s,
                      "episodes": episodes, "task": dict(task),
                      "selected_generation": gen, "holdout_seeds": list(holdout),
                      "start_holdout_reward_per_step": start, "holdout_reward_per_step": fit,
                      "x": [float(v) for v in x], "history": history}
    return gait
