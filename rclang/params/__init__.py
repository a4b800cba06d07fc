"""The parameter store: each robot's calibrations in one strictly checked JSON document."""

from .codec import (
    CodecError,
    decode_calibration,
    decode_model,
    encode_calibration,
    encode_model,
)
from .store import (
    CalibrationDiff,
    CorruptStore,
    ForeignStore,
    InMemoryStore,
    ParameterStore,
    StoreError,
    StoreLocked,
    VersionNotFound,
    default_store_dir,
    diff,
    fit_rms_mm,
    fitted_residuals_mm,
)

__all__ = [
    "CalibrationDiff",
    "CodecError",
    "CorruptStore",
    "ForeignStore",
    "InMemoryStore",
    "ParameterStore",
    "StoreError",
    "StoreLocked",
    "VersionNotFound",
    "decode_calibration",
    "decode_model",
    "default_store_dir",
    "diff",
    "encode_calibration",
    "encode_model",
    "fit_rms_mm",
    "fitted_residuals_mm",
]
