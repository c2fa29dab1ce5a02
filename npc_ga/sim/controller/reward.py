"""The per-control-step reward of controller episodes, and the end-of-episode fitness.

Per second of simulated time, with v the forward (+x) speed of the centre of mass
and v* = target_speed:

    r = w_progress * min(v, v*) - w_track * (v - v*)^2 + w_alive
        - w_upright * tilt^2 - w_effort * mean((tau / limit)^2)

- The first three terms score only while a foot touches the ground: nothing is
  earned in flight.
- Standing still earns w_alive - w_track * v*^2 per second, below zero with the
  defaults (0.5 - 1.0); walking at v* earns w_progress * v* + w_alive (1.5); a lunge
  earns for the second or two it lasts, then the episode ends. So the reward is
  a speed-tracking one, not distance with a fixed fall penalty, which rewards
  lunging.
- tilt is the torso's angle from vertical in rad; tau the joint torques of the
  control step's first physics step (the servo's, npc_ga/sim/controller/servo.py).
- An episode's fitness is the sum of r * control_dt, minus fall_penalty when it
  ended by fall, flight or a blow-up.
"""

from __future__ import annotations

from npc_ga.sim.controller.config import ControllerConfig


class Reward:
    """The reward terms of one config, with the weights pre-multiplied by control_dt."""

    def __init__(self, cfg: ControllerConfig):
        dt = cfg.control_dt
        self.target = cfg.target_speed
        self.progress = cfg.w_progress * dt
        self.track = cfg.w_track * dt
        self.alive = cfg.w_alive * dt
        self.upright = cfg.w_upright * dt
        self.effort = cfg.w_effort * dt
        self.fall_penalty = cfg.fall_penalty

    def step(self, speed: float, tilt: float, effort: float, grounded: bool) -> float:
        """Return the reward of one control step.

        Args:
            speed: forward CoM speed, m/s.
            tilt: torso tilt from vertical, rad.
            effort: mean over actuated DoFs of (tau / limit)^2, in [0, 1].
            grounded: a foot touches the ground.

        Returns:
            The step's reward (already times control_dt).
        """
        r = -self.upright * tilt * tilt - self.effort * effort
        if grounded:
            err = speed - self.target
            r += self.progress * (speed if speed < self.target else self.target) - self.track * err * err + self.alive
        return r
