"""Scenario configuration: the frozen dataclass of a whole scenario file,
:class:`Scenario`, and (re-exported) the dataclasses of its tables, one module per group:
:mod:`.world` (the run, goal, obstacles, layout, variation), :mod:`.robots` (leader,
followers, formation and the controllers' gains), :mod:`.sensors` (camera, tag, lidar,
sensing, comms), :mod:`.faults` and :mod:`.plant`.

Each field carries its unit, a one-line doc and, where it matters, a valid range in its
``metadata`` (:func:`.fields.spec`); :mod:`vision_transport.config.loader` checks types
and ranges against them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from vision_transport.config.faults import (
    FAULT_INTERVAL_KINDS,
    FaultInterval,
    FaultsConfig,
)
from vision_transport.config.plant import LEADER_FIXES, PLANT_MODELS, PlantConfig
from vision_transport.config.robots import (
    UNTRUSTED_ACTIONS,
    ConstraintConfig,
    ControllerConfig,
    EstimatorConfig,
    FollowerConfig,
    FormationConfig,
    LeaderConfig,
    LimitsConfig,
    PreservationConfig,
    TrackingConfig,
)
from vision_transport.config.sensors import (
    RENDER_MODES,
    SENSING_MODES,
    CameraConfig,
    CommsConfig,
    LidarConfig,
    SensingConfig,
    TagConfig,
)
from vision_transport.config.world import (
    COLLISION_MODES,
    LAYOUT_KINDS,
    GoalConfig,
    LayoutConfig,
    ObstacleConfig,
    PersonConfig,
    ScenarioMeta,
    VariationConfig,
    WorldConfig,
)
from vision_transport.control.baselines import CONTROLLER_KINDS
from vision_transport.control.camera_pan import CAMERA_LAWS
from vision_transport.control.constraint_set import TERM_METHODS
from vision_transport.control.leader import SWITCHING_MODES
from vision_transport.control.preservation import HEADING_MODES

__all__ = [
    "CAMERA_LAWS",
    "COLLISION_MODES",
    "CONTROLLER_KINDS",
    "CameraConfig",
    "CommsConfig",
    "ConstraintConfig",
    "ControllerConfig",
    "EstimatorConfig",
    "FAULT_INTERVAL_KINDS",
    "FaultInterval",
    "FaultsConfig",
    "FollowerConfig",
    "FormationConfig",
    "GoalConfig",
    "HEADING_MODES",
    "LAYOUT_KINDS",
    "LEADER_FIXES",
    "LayoutConfig",
    "LeaderConfig",
    "LidarConfig",
    "LimitsConfig",
    "ObstacleConfig",
    "PersonConfig",
    "PLANT_MODELS",
    "PlantConfig",
    "PreservationConfig",
    "RENDER_MODES",
    "SENSING_MODES",
    "SWITCHING_MODES",
    "Scenario",
    "ScenarioMeta",
    "SensingConfig",
    "TERM_METHODS",
    "TagConfig",
    "TrackingConfig",
    "UNTRUSTED_ACTIONS",
    "VariationConfig",
    "WorldConfig",
]


@dataclass(frozen=True)
class Scenario:
    """A whole scenario file."""

    scenario: ScenarioMeta = field(default_factory=ScenarioMeta)
    goal: GoalConfig = field(default_factory=GoalConfig)
    leader: LeaderConfig = field(default_factory=LeaderConfig)
    followers: tuple[FollowerConfig, ...] = field(default_factory=tuple)
    formation: FormationConfig = field(default_factory=FormationConfig)
    limits: LimitsConfig = field(default_factory=LimitsConfig)
    tracking: TrackingConfig = field(default_factory=TrackingConfig)
    preservation: PreservationConfig = field(default_factory=PreservationConfig)
    camera: CameraConfig = field(default_factory=CameraConfig)
    tag: TagConfig = field(default_factory=TagConfig)
    lidar: LidarConfig = field(default_factory=LidarConfig)
    obstacles: tuple[ObstacleConfig, ...] = field(default_factory=tuple)
    people: tuple[PersonConfig, ...] = field(default_factory=tuple)
    constraints: tuple[ConstraintConfig, ...] = field(default_factory=tuple)
    comms: CommsConfig = field(default_factory=CommsConfig)
    variation: VariationConfig = field(default_factory=VariationConfig)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    sensing: SensingConfig = field(default_factory=SensingConfig)
    world: WorldConfig = field(default_factory=WorldConfig)
    layout: LayoutConfig = field(default_factory=LayoutConfig)
    faults: FaultsConfig = field(default_factory=FaultsConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    plant: PlantConfig = field(default_factory=PlantConfig)
