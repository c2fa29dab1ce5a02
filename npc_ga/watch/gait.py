"""`npc-ga gait`: re-simulate an individual and read its gait; for a controller, also its robustness.

The gait facts come from the recorded poses (npc_ga.sim.controller.gait): survival,
forward distance and speed, alternating touchdowns, the largest torso tilt, the
highest pelvis and the time in flight. A controller is run on its nominal
episode (no noise, no push) for as long as asked, and then on K unseen
randomized episodes, with pushes as its run configures them, drawn from a
stream that training never uses.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

from npc_ga.errors import ConfigError

TRIAL_SECONDS = 10.0  # a trial walks if it lasts this long
WALK_SPEED_SHARE = 0.5  # ... at no less than this share of the target speed on average


@dataclass(frozen=True)
class GaitReport:
    """What `npc-ga gait` prints: the nominal episode's gait and, for a controller, the trials."""

    source: str
    kind: str
    seconds: float
    end_reason: str
    facts: object  # npc_ga.sim.controller.gait.GaitFacts
    trials: list = field(default_factory=list)  # one dict per trial episode

    @property
    def walked(self) -> int:
        """Trials that walked TRIAL_SECONDS."""
        return sum(1 for t in self.trials if t["walked"])

    def to_dict(self) -> dict:
        """Return the report as one JSON-able dict."""
        out = {
            "source": self.source,
            "kind": self.kind,
            "seconds": self.seconds,
            "end_reason": self.end_reason,
            **self.facts.to_dict(),
        }
        if self.trials:
            out["trials"] = len(self.trials)
            out["trials_walked"] = self.walked
            out["trial_episodes"] = self.trials
        return out

    def lines(self) -> list[str]:
        """Return the report as readable lines, then the JSON line."""
        f = self.facts
        out = [
            f"{self.source}: {self.kind}, {'nominal episode of ' if self.kind == 'controller' else ''}"
            f"{f.survival_time:.2f} s simulated, ended by {self.end_reason}",
            f"survival {f.survival_time:.2f} s, forward distance {f.distance:.2f} m, mean speed {f.mean_speed:.2f} m/s",
            f"touchdowns {f.touchdowns} ({f.alternating_touchdowns} alternating left/right), "
            f"largest torso tilt {f.max_tilt_deg:.1f} deg, highest pelvis {f.max_pelvis_height:.3f} m, "
            f"time in flight {f.flight_time:.2f} s (longest {f.longest_flight:.2f} s){', FLEW' if f.flew else ''}",
        ]
        if self.trials:
            out.append(
                f"trials: {self.walked} of {len(self.trials)} unseen randomized episodes walk {TRIAL_SECONDS:g} s"
            )
        out.append(json.dumps(self.to_dict(), sort_keys=True))
        return out


def walked(facts, end_reason: str, target_speed: float, seconds: float = TRIAL_SECONDS) -> bool:
    """Whether an episode walked: it lasted `seconds` without a fall or flight, at half the target speed or more."""
    return (
        end_reason == "max_length"
        and not facts.flew
        and facts.survival_time >= seconds - 1e-9
        and facts.mean_speed >= WALK_SPEED_SHARE * target_speed
    )


def gait_report(ind, seconds: float = 20.0, trials: int = 0) -> GaitReport:
    """Re-simulate `ind` (npc_ga.watch.resimulate.Individual) and read its gait.

    Args:
        ind: the individual, of either genome kind.
        seconds: a controller's nominal episode length (a force tape runs its own episode).
        trials: a controller's unseen randomized episodes of TRIAL_SECONDS each.

    Raises:
        ConfigError: trials for a force tape, or a bad number of seconds or trials.
    """
    from npc_ga.sim.controller.gait import gait_facts

    kind = ind.config.genome.kind
    if not seconds > 0:
        raise ConfigError("--seconds", seconds, "a number > 0")
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 0:
        raise ConfigError("--trials", trials, "an integer >= 0")
    if kind != "controller":
        if trials:
            raise ConfigError("--trials", trials, "0 for a force tape: its episode has no randomized conditions")
        from npc_ga.watch.resimulate import resimulate

        replay = resimulate(ind)
        return GaitReport(
            ind.source, kind, replay.result.sim_time, replay.result.end_reason.value, gait_facts(replay.trajectory)
        )
    from npc_ga.sim.behaviour import BehaviourSimulator
    from npc_ga.sim.controller import conditions

    sim = BehaviourSimulator(ind.config)
    nominal = sim.nominal(ind.genes, seconds)
    results = trial_episodes(sim, ind.genes, trials, conditions.TEST)
    return GaitReport(ind.source, kind, seconds, nominal.end_reason.value, gait_facts(nominal.trajectory), results)


def trial_episodes(sim, genes, count: int, purpose: int) -> list[dict]:
    """Run `count` randomized episodes of TRIAL_SECONDS, pushes as the run configures them.

    Args:
        sim: the run's BehaviourSimulator.
        genes: the controller's genes.
        count: how many episodes: trial k is drawn from (run seed, k, episode 0, purpose).
        purpose: conditions.TEST (`npc-ga gait --trials`) or conditions.VALIDATE
            (`npc-ga select`): streams that training never uses, and that differ.

    Returns:
        One dict per episode: its conditions, ending, survival, distance, reward and
        whether it walked.
    """
    from npc_ga.sim.controller import conditions
    from npc_ga.sim.controller.gait import gait_facts

    cfg = sim.config.controller
    out = []
    for k in range(count):
        cond = conditions.draw(cfg, sim.config.seed, k, 0, sim.simulator.dofs, purpose)
        episode = sim.episode(genes, cond, TRIAL_SECONDS)
        facts = gait_facts(episode.trajectory)
        out.append(
            {
                "trial": k,
                **cond.describe(),
                "end_reason": episode.end_reason.value,
                "survival_time": round(facts.survival_time, 4),
                "distance": round(facts.distance, 4),
                "reward": round(episode.reward, 4),
                "walked": walked(facts, episode.end_reason.value, cfg.target_speed),
            }
        )
    return out
