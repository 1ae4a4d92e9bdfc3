"""Test-rig data (Wei 2020, sect. 6): read recordings, measure the TE, compare it with the model,
identify component errors, and a virtual rig that produces realistic recordings.

Layers: :mod:`~swingdrive.rig.io` (files -> clean, unwrapped chunks: :mod:`~swingdrive.rig.sources` reads
the columns, :mod:`~swingdrive.rig.cleaning` checks, repairs and unwraps them), :mod:`~swingdrive.rig.analysis`
(TE, synchronous average, orders), :mod:`~swingdrive.rig.compare` and :mod:`~swingdrive.rig.identify`
(against the TE model), :mod:`~swingdrive.rig.synth` and :mod:`~swingdrive.rig.virtual` (the virtual
rig), :mod:`~swingdrive.rig.plot` (figures). The datasheet tests: :mod:`~swingdrive.rig.hysteresis`
(torque–angle loop), :mod:`~swingdrive.rig.bidirectional` (TE both ways), :mod:`~swingdrive.rig.loops`
and :mod:`~swingdrive.rig.virtual_tests` (their virtual rig), :mod:`~swingdrive.rig.datasheet` (the
datasheet table). See ``docs/rig.md``.
"""

from swingdrive.rig.analysis import (
    ExpectedOrder,
    OrderComponent,
    RigAnalysis,
    analyze_arrays,
    analyze_file,
    analyze_recording,
    expected_orders,
    hunting_revolutions,
    te_from_angles,
)
from swingdrive.rig.bidirectional import BidirectionalResult, analyze_bidirectional
from swingdrive.rig.cleaning import Recording, RepairReport
from swingdrive.rig.datasheet import DatasheetTable, datasheet_table
from swingdrive.rig.hysteresis import HysteresisResult, analyze_hysteresis
from swingdrive.rig.io import open_recording, read_recording
from swingdrive.rig.sources import Encoder, ReadOptions
from swingdrive.rig.synth import EncoderModel, VirtualRig, order_te, periodic_te, simulate, simulate_arrays, write_recording

__all__ = [
    "BidirectionalResult", "DatasheetTable", "HysteresisResult", "analyze_bidirectional", "analyze_hysteresis",
    "datasheet_table",
    "Encoder", "EncoderModel", "ExpectedOrder", "OrderComponent", "ReadOptions", "Recording", "RepairReport",
    "RigAnalysis", "VirtualRig", "analyze_arrays", "analyze_file", "analyze_recording", "expected_orders",
    "hunting_revolutions", "open_recording", "order_te", "periodic_te", "read_recording", "simulate",
    "simulate_arrays", "te_from_angles", "write_recording",
]
