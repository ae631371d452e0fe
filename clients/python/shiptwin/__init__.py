"""Python client of the shiptwin REST + WebSocket API (docs/api.md of the server).

    import shiptwin
    client = shiptwin.Client("http://localhost:8080")
    ship = client.create_twin(sea={"sea_state": 5})
    for frame in ship.stream(types={"telemetry"}):
        ...
"""
from .binary import FIELDS as BINARY_FIELDS, SUBPROTOCOL, FrameError, decode_frame, encode_frame
from .client import Client, TelemetryRows, Twin
from .errors import ApiError, FieldError
from .models import (Ensemble, EnsembleSpread, Estimate, Event, ForecastResult, Job, JobMessage,
                     Limits, MeasurementAck, MeasurementRejection, Metrics, MetricsBlock, NmeaInfo,
                     SeaEffective, SeaStatePreset, TwinView, Version, TelemetryFrame,
                     HelloMessage, GapMessage, ErrorMessage, PongMessage, MeasureAckMessage)
from .stream import AsyncStream, Stream

__version__ = "0.1.0"
__all__ = ["Client", "Twin", "TelemetryRows", "ApiError", "FieldError", "Stream", "AsyncStream",
           "decode_frame", "encode_frame", "FrameError", "SUBPROTOCOL", "BINARY_FIELDS",
           "TwinView", "Metrics", "MetricsBlock", "ForecastResult", "Ensemble",
           "EnsembleSpread", "Event", "MeasurementAck",
           "MeasurementRejection", "Version", "SeaStatePreset", "NmeaInfo", "Limits",
           "SeaEffective", "Estimate", "TelemetryFrame", "HelloMessage", "GapMessage",
           "ErrorMessage", "PongMessage", "MeasureAckMessage", "Job", "JobMessage"]
