"""The teleoperation pipeline: forces -> signal -> mapping -> command -> trajectory -> IK -> q.

``Pipeline`` composes one small stage class per package (stages.py); ``Pipeline.step`` is one
control cycle, ``Pipeline.run`` replays a recording at the control rate. See docs/teleop.md.
"""

from .pipeline import Pipeline, PipelineConfig
from .results import CycleOutput, RunResult
from .stages import IKStage, MappingStage, ModesStage, SignalStage, TrajectoryStage

__all__ = ["CycleOutput", "IKStage", "MappingStage", "ModesStage", "Pipeline", "PipelineConfig",
           "RunResult", "SignalStage", "TrajectoryStage"]
