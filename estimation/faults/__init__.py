"""Sensor-fault detection of one strut (or a batch of struts): batch and streaming forms."""

from estimation.faults.detect import detect_faults
from estimation.faults.encoder_steps import ENCODER_STEP_THRESHOLD_M, encoder_step_spans
from estimation.faults.spec import (
    ACCEL_FAULTS,
    ENCODER_FAULTS,
    FaultReport,
    FaultSpec,
    FaultThresholds,
    SensorFault,
    fault_thresholds,
)
from estimation.faults.stream import FaultMonitor, FaultMonitorState

__all__ = [
    "ACCEL_FAULTS",
    "ENCODER_FAULTS",
    "ENCODER_STEP_THRESHOLD_M",
    "FaultMonitor",
    "FaultMonitorState",
    "FaultReport",
    "FaultSpec",
    "FaultThresholds",
    "SensorFault",
    "detect_faults",
    "encoder_step_spans",
    "fault_thresholds",
]
