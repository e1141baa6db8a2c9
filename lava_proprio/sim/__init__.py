"""MuJoCo simulation of a QB-SoftHand-like hand exploring YCB objects (docs/simulator.md)."""

from lava_proprio.sim.hand import FINGERS, SENSOR_FINGERS, HandParams
from lava_proprio.sim.objects import ObjectSpec, load_object_table, select_objects
from lava_proprio.sim.protocol import PHASES, Protocol, Timeline
from lava_proprio.sim.scene import Scene, build_scene
from lava_proprio.sim.sensor import StretchSensorModel
from lava_proprio.sim.simulate import CHANNEL_NAMES, SimulationUnstable, simulate_dataset
from lava_proprio.sim.trial import (AFTER_OPEN_S, MAX_OBJECT_SPEED, TrialResult, TrialRunner, Variation, make_variation,
                                   simulation_rng, wrist_pose)

__all__ = ["FINGERS", "SENSOR_FINGERS", "HandParams", "ObjectSpec", "load_object_table", "select_objects",
           "PHASES", "Protocol", "Timeline", "Scene", "build_scene", "StretchSensorModel", "CHANNEL_NAMES",
           "simulate_dataset", "SimulationUnstable", "AFTER_OPEN_S", "MAX_OBJECT_SPEED", "TrialResult", "TrialRunner", "Variation", "make_variation", "simulation_rng", "wrist_pose"]
