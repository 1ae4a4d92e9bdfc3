"""Reading rig recordings: formats, column mapping, encoder counts, and every bad-data case of issue 5.

Each bad-data case either raises a DataError whose message names the column/row/rule (checked with
``match``) or is repaired and reported; in every case the input file is hashed before and after to
prove it is never modified.
"""

import gzip
import hashlib
import math

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq
import pytest

from swingdrive.design import PAPER_DESIGN, Design
from swingdrive.exceptions import ConfigError, DataError
from swingdrive.rig.analysis import analyze_file
from swingdrive.rig.cleaning import Recording
from swingdrive.rig.io import open_recording, read_recording
from swingdrive.rig.sources import Encoder, ReadOptions
from swingdrive.rig.synth import EncoderModel, VirtualRig, order_te, simulate_arrays

D = PAPER_DESIGN
ORDERS = [(12, 0.01, 30.0), (60, 0.002, -45.0)]  # (order, amplitude [deg], phase [deg])
# 5 kHz: 1125 samples per output revolution at 1600 r/min; 1.0 s = 4.4 output revolutions. Small and fast,
# and still 4x the highest expected order (120) in resolution.
RIG = VirtualRig(duration_s=1.0, sample_rate_hz=5000.0, seed=3)


def sha(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def rec():
    return simulate_arrays(order_te(ORDERS, D.signed_ratio), D.signed_ratio, RIG)


def write(path, cols: dict):
    table = pa.table({k: np.asarray(v) for k, v in cols.items()})
    if path.suffix == ".parquet":
        pq.write_table(table, path)
    else:
        pacsv.write_csv(table, path)
    return path


def refused(path, match, options=None, design=D):
    """Analysis of ``path`` raises DataError matching ``match``; the file is unchanged."""
    before = sha(path)
    with pytest.raises(DataError, match=match):
        analyze_file(path, design, options)
    assert sha(path) == before


def repaired(path, options=None):
    before = sha(path)
    r = analyze_file(path, D, options)
    assert sha(path) == before
    return r


# --- formats and mapping -------------------------------------------------------------------------
def test_csv_parquet_and_gzip_read_the_same_samples(tmp_path, rec):
    # The same table through three readers must give bit-identical cleaned angles (same parser of numbers).
    a = read_recording(write(tmp_path / "r.parquet", rec))
    b = read_recording(write(tmp_path / "r.csv", rec))
    with open(tmp_path / "r.csv", "rb") as src, gzip.open(tmp_path / "r.csv.gz", "wb") as dst:
        dst.write(src.read())
    c = read_recording(tmp_path / "r.csv.gz")
    for key in ("time_s", "input_deg", "output_deg", "torque_Nm"):
        np.testing.assert_array_equal(a[key], b[key])
        np.testing.assert_array_equal(a[key], c[key])


def test_wrapped_and_cumulative_angles_unwrap_to_the_same_path(rec):
    # Wrapped readings differ from cumulative ones by whole turns only; after unwrapping the paths must agree
    # to float rounding of the 360-multiples (1e-9 deg over ~10^4 deg of travel).
    cum = simulate_arrays(order_te(ORDERS, D.signed_ratio), D.signed_ratio, VirtualRig(**{**RIG.__dict__, "angles": "cumulative"}))
    w = read_recording(Recording.from_arrays(time_s=rec["time_s"], input_deg=rec["input_deg"], output_deg=rec["output_deg"]))
    c = read_recording(Recording.from_arrays(time_s=cum["time_s"], input_deg=cum["input_deg"], output_deg=cum["output_deg"]))
    assert w["report"].wraps["input"] >= 26  # 1600 r/min for 1 s: 26.7 input turns, one wrap each
    np.testing.assert_allclose(w["input_deg"] - w["input_deg"][0], c["input_deg"] - c["input_deg"][0], atol=1e-9)
    np.testing.assert_allclose(w["output_deg"] - w["output_deg"][0], c["output_deg"] - c["output_deg"][0], atol=1e-9)


def test_column_names_are_mapped_by_options(tmp_path, rec):
    path = write(tmp_path / "m.csv", {"t": rec["time_s"], "enc1": rec["input_deg"], "enc2": rec["output_deg"], "load": rec["torque_Nm"]})
    opts = ReadOptions(time_col="t", input_col="enc1", output_col="enc2", torque_col="load")
    r = repaired(path, opts)
    # the torque column was found through the mapping: its mean is the simulated 20 N m within 5 noise sigma/sqrt(n)
    assert abs(r.torque["mean"] - 20.0) < 5 * 0.2 / math.sqrt(5000)


def test_no_time_column_uses_the_sample_rate(tmp_path, rec):
    path = write(tmp_path / "nt.parquet", {"input_deg": rec["input_deg"], "output_deg": rec["output_deg"]})
    r = repaired(path, ReadOptions(time_col=None, sample_rate_hz=5000.0))
    assert r.sample_rate_hz == pytest.approx(5000.0, rel=1e-12)
    with pytest.raises(ConfigError, match=r"time_col=None: without a time column give sample_rate_hz \[Hz\]"):
        ReadOptions(time_col=None)


def test_comment_lines_before_the_header_are_skipped(tmp_path, rec):
    path = write(tmp_path / "c.csv", rec)
    text = path.read_text()
    path.write_text("# rig: DJZJ, 1600 r/min, 20 N m\n# encoder: HEIDENHAIN\n" + text)
    r = repaired(path)
    assert r.samples == rec["time_s"].size  # every data row read, none lost to the comments


def test_chunk_boundaries_do_not_change_the_result(tmp_path, rec):
    # Streaming must be exact: carry-over of unwrapping, duplicates and resampling across chunk edges.
    t = rec["time_s"].copy()
    t[997] = t[996]  # a duplicate right at a chunk edge (chunk_rows=997)
    cols = {**rec, "time_s": t}
    cols["output_deg"] = rec["output_deg"].copy()
    cols["output_deg"][1994] = np.nan  # a missing value at the next edge
    path = write(tmp_path / "b.parquet", cols)
    big = analyze_file(path, D, ReadOptions())
    small = analyze_file(path, D, ReadOptions(chunk_rows=997))
    np.testing.assert_allclose(small.sync_te_deg, big.sync_te_deg, rtol=0, atol=1e-12)
    assert small.report.duplicate_rows == big.report.duplicate_rows == 1
    assert small.report.nan_rows == big.report.nan_rows == 1


# --- encoder counts and counter overflow --------------------------------------------------------
def _counts_rig(bits, start=1.0):
    # 5000 lines x 4 = 20000 counts/rev (65"/count); 2^16 counts are 3.28 turns, not a whole number of them
    enc = EncoderModel(lines=5000, counts_per_line=4)
    # start 1 deg in, so that both counters start inside their range (a counter that has wrapped before the
    # recording starts has lost its absolute frame, see below)
    return VirtualRig(**{**RIG.__dict__, "angles": "counts", "counter_bits": bits, "input_start_deg": start,
                         "input_encoder": enc, "output_encoder": EncoderModel(lines=5000, counts_per_line=4, accuracy_arcsec=10.0)})


def test_counter_overflow_is_detected_and_unwrapped(tmp_path):
    te = order_te(ORDERS, D.signed_ratio)
    wide = simulate_arrays(te, D.signed_ratio, _counts_rig(None))
    narrow = simulate_arrays(te, D.signed_ratio, _counts_rig(16))
    assert narrow["input_counts"].max() < 2**16  # the 16-bit counter really wrapped
    opts = ReadOptions(input_encoder=Encoder(5000, 4), output_encoder=Encoder(5000, 4))
    a = repaired(write(tmp_path / "w.parquet", wide), opts)
    b = repaired(write(tmp_path / "n.parquet", narrow), opts)
    # truth: how often the 64-bit count crosses a multiple of 2^16 (26.7 input turns x 20000 / 65536 ~ 8)
    crossings = {side: int(np.floor(wide[f"{side}_counts"].max() / 2**16) - np.floor(wide[f"{side}_counts"].min() / 2**16))
                 for side in ("input", "output")}
    assert crossings["input"] >= 8
    assert b.report.overflows == crossings
    assert f"input counter overflowed {crossings['input']} time(s) (16-bit counter), unwrapped" in b.report.lines()
    # unwrapped counts carry the same information: identical averages (the counts are the same modulo 2^16)
    np.testing.assert_allclose(b.sync_te_deg, a.sync_te_deg, atol=1e-12)
    # and the known counter width gives the same as detection
    c = repaired(write(tmp_path / "n2.parquet", narrow), ReadOptions(input_encoder=Encoder(5000, 4, 16), output_encoder=Encoder(5000, 4, 16)))
    np.testing.assert_allclose(c.sync_te_deg, a.sync_te_deg, atol=1e-12)
    # A counter already wrapped at the first sample (start just below 0: 65535) is off by 2^16 counts = 3.28
    # turns, so the absolute frame is lost, but the TE is the same: equal order amplitudes.
    early = simulate_arrays(te, D.signed_ratio, _counts_rig(16, start=0.0))
    assert early["input_counts"][0] > 60000
    e = repaired(write(tmp_path / "n3.parquet", early), opts)
    ref = repaired(write(tmp_path / "w3.parquet", simulate_arrays(te, D.signed_ratio, _counts_rig(None, start=0.0))), opts)
    for order in (12, 60):  # resampled at other bin offsets: equal within 3 sigma of the (65" count) noise
        assert abs(e.amplitude_at(order) - ref.amplitude_at(order)) < 3 * ref.amplitude_sigma_deg


def test_counts_that_are_not_integers_are_refused(tmp_path, rec):
    path = write(tmp_path / "f.csv", {"time_s": rec["time_s"], "input_counts": rec["input_deg"], "output_counts": rec["output_deg"]})
    refused(path, r"input_counts = [0-9.]+ at data row \d+ is not a whole number of counts; encoder counts must be integers",
            ReadOptions(input_encoder=Encoder(4096), output_encoder=Encoder(4096)))


def test_a_jump_that_is_no_counter_overflow_is_refused(tmp_path):
    narrow = simulate_arrays(order_te(ORDERS, D.signed_ratio), D.signed_ratio, _counts_rig(None))
    narrow["output_counts"] = narrow["output_counts"].copy()
    narrow["output_counts"][2500:] += 6000  # a glitch of 108 deg, not a power of two
    path = write(tmp_path / "g.parquet", narrow)
    refused(path, r"output_counts jumps by 108.3\d* deg at data row 2501, expected about 0.32\d* deg .*not recognised, or wrong --output-lines",
            ReadOptions(input_encoder=Encoder(5000, 4), output_encoder=Encoder(5000, 4)))


# --- bad rows ------------------------------------------------------------------------------------
def test_nan_rows_are_dropped_and_reported(tmp_path, rec):
    cols = {k: v.copy() for k, v in rec.items()}
    cols["input_deg"][100] = np.nan
    cols["output_deg"][[500, 501]] = np.nan
    r = repaired(write(tmp_path / "n.csv", cols))
    assert r.report.nan_rows == 3
    assert "dropped 3 row(s) with a missing or non-finite value (first at data row 101)" in r.report.lines()
    # 3 lost samples of 5000 do not move the order 12 amplitude by more than 0.5 %
    assert r.amplitude_at(12) == pytest.approx(0.01, rel=5e-3)


def test_too_many_nan_rows_are_refused(tmp_path, rec):
    cols = {k: v.copy() for k, v in rec.items()}
    cols["output_deg"][::10] = np.nan  # 10 % of the rows
    refused(write(tmp_path / "n.parquet", cols), r"500 of 5000 rows \(10 %\) are unusable .* more than max_bad_fraction=0.05")


def test_duplicate_timestamps_are_dropped_and_reported(tmp_path, rec):
    cols = {k: v.copy() for k, v in rec.items()}
    for k in (200, 400):
        for name in cols:
            cols[name][k] = cols[name][k - 1]  # an exact repeat of the previous row
    cols["output_deg"][400] += 1e-3  # ... and one with a different angle at the same time
    r = repaired(write(tmp_path / "d.csv", cols))
    assert "dropped 2 row(s) repeating the previous timestamp, 1 of them with different angles (first at data row 201); " \
           "the first row of each timestamp is kept" in r.report.lines()


def test_time_running_backwards_is_refused(tmp_path, rec):
    cols = {k: v.copy() for k, v in rec.items()}
    cols["time_s"][300] = cols["time_s"][298]
    refused(write(tmp_path / "b.csv", cols), r"time runs backwards at data row 301 \(time_s = 0.0596 s after 0.0598 s\); a recording must be in time order")


def test_gaps_are_excluded_from_the_average_and_reported(tmp_path, rec):
    keep = np.ones(rec["time_s"].size, bool)
    keep[1000:1250] = False  # 50 ms missing: 0.22 output revolutions
    cols = {k: v[keep] for k, v in rec.items()}
    r = repaired(write(tmp_path / "g.parquet", cols))
    line = [s for s in r.report.lines() if "gap" in s][0]
    assert line.startswith("1 gap(s) in time, longest 0.0502 s (first at t = 0.1998 s)")
    # the gap's resampled points were excluded: about 0.22 rev x 1024 bins, none interpolated across
    assert 200 < r.report.gap_points_excluded < 260
    assert r.sync_count.min() == r.revolutions - 1 and r.sync_count.max() == r.revolutions
    # the orders survive: the remaining revolutions still hold them (within 1 %)
    assert r.amplitude_at(12) == pytest.approx(0.01, rel=1e-2)


def test_a_gap_in_the_only_revolution_is_refused(tmp_path, rec):
    n = int(1.05 * 1125)  # a bit more than one output revolution
    keep = np.zeros(rec["time_s"].size, bool)
    keep[:n] = True
    keep[300:400] = False
    cols = {k: v[keep] for k, v in rec.items()}
    refused(write(tmp_path / "g1.parquet", cols), r"gaps in the recording leave \d+ of 1024 angle bins without data")


def test_less_than_one_output_revolution_is_refused(tmp_path, rec):
    cols = {k: v[:560] for k, v in rec.items()}  # 560 of 1125 samples per output revolution
    refused(write(tmp_path / "s.csv", cols), r"covers 0.497 output revolutions \(the input turned 1073.\d+ deg, i = 6\); "
                                              r"a synchronous average needs at least one whole output revolution")


# --- files that are not what they claim -----------------------------------------------------------
def test_missing_or_misnamed_column_is_refused(tmp_path, rec):
    path = write(tmp_path / "x.csv", {"time_s": rec["time_s"], "Input_Deg": rec["input_deg"], "output_deg": rec["output_deg"]})
    refused(path, r"missing column 'input_deg' \(did you mean 'Input_Deg'\?\); columns present: time_s, Input_Deg, output_deg; "
                  r"map it with the column options")
    counts = write(tmp_path / "k.csv", {"time_s": rec["time_s"], "input_counts": np.arange(rec["time_s"].size), "output_deg": rec["output_deg"]})
    refused(counts, r"missing column 'input_deg'.*the file holds input_counts: give --input-lines \(and --counts-per-line\)")


def test_parquet_named_csv_and_text_named_parquet_are_refused(tmp_path, rec):
    pq_path = write(tmp_path / "a.parquet", rec)
    fake_csv = tmp_path / "a.csv"
    fake_csv.write_bytes(pq_path.read_bytes())
    refused(fake_csv, r"its name says CSV, but the file is a Parquet file \(starts with 'PAR1'\)")
    fake_pq = tmp_path / "b.parquet"
    fake_pq.write_text("time_s,input_deg,output_deg\n0,0,0\n")
    refused(fake_pq, r"its name says Parquet, but the file is text \(no 'PAR1' signature\)")


def test_empty_binary_headerless_and_header_only_files_are_refused(tmp_path, rec):
    empty = tmp_path / "e.csv"
    empty.write_bytes(b"")
    refused(empty, r"the file is empty, not a recording")
    binary = tmp_path / "bin.csv"
    binary.write_bytes(bytes(range(256)) * 4)
    refused(binary, r"says CSV, but the file holds binary data \(NUL bytes\), not text")
    headerless = tmp_path / "h.csv"
    headerless.write_text("0.0,1.0,2.0\n0.1,1.5,2.1\n")
    refused(headerless, r"the first line \(0.0,1.0,2.0...\) holds numbers, not column names")
    header_only = tmp_path / "ho.csv"
    header_only.write_text("time_s,input_deg,output_deg\n")
    refused(header_only, r"the recording holds no data rows")


def test_a_non_numeric_value_is_refused(tmp_path, rec):
    path = write(tmp_path / "t.csv", rec)
    lines = path.read_text().splitlines()
    fields = lines[1000].split(",")
    fields[2] = "abc"
    lines[1000] = ",".join(fields)
    path.write_text("\n".join(lines) + "\n")
    refused(path, r"column 'output_deg' holds 'abc', which is not a number")


def test_angles_in_radians_are_recognised(tmp_path, rec):
    cols = dict(rec)
    cols["input_deg"] = np.radians(rec["input_deg"])
    cols["output_deg"] = np.radians(rec["output_deg"])
    refused(write(tmp_path / "rad.csv", cols), r"the input angle runs backwards at data row \d+ .*the angles look like radians; the rig needs degrees")


def test_a_ratio_that_does_not_match_the_design_is_refused(tmp_path, rec):
    path = write(tmp_path / "r.parquet", rec)
    other = Design(ring_teeth=14, waves=2, distribution_radius=48.0, rod_length=12.0, base_radius=40.0, roller_radius=6.0)
    refused(path, r"ratio input/output = 6.000\d+ does not match the design's signed ratio 7 within 2 %: wrong --config", design=other)
    swapped = write(tmp_path / "sw.parquet", {"time_s": rec["time_s"], "input_deg": rec["output_deg"], "output_deg": rec["input_deg"]})
    refused(swapped, r"ratio input/output = 0.16\d+ .*input and output columns look swapped")


def test_an_output_encoder_counting_the_other_way_is_recognised_and_mapped(tmp_path, rec):
    cols = dict(rec)
    cols["output_deg"] = np.mod(-rec["output_deg"], 360.0)
    path = write(tmp_path / "inv.parquet", cols)
    refused(path, r"ratio input/output = -6.000\d+ does not match .*the output encoder counts the other way round: pass --invert-output")
    r = repaired(path, ReadOptions(invert_output=True))
    # with the sign restored the orders come back (within 0.5 %: encoder error and noise)
    assert r.amplitude_at(12) == pytest.approx(0.01, rel=5e-3)
    assert "output angle negated (--invert-output)" in r.notes


def test_an_angle_glitch_is_refused(tmp_path, rec):
    cols = {k: v.copy() for k, v in rec.items()}
    cols["output_deg"][777] = np.mod(cols["output_deg"][777] + 100.0, 360.0)
    refused(write(tmp_path / "gl.parquet", cols), r"output_deg jumps by 100.\d+ deg at data row 778, expected about 0.32\d* deg from the speed")


def test_a_standing_rig_and_too_coarse_sampling_are_refused(tmp_path, rec):
    n = 200
    still = write(tmp_path / "st.csv", {"time_s": np.arange(n) / 5000.0, "input_deg": np.full(n, 10.0), "output_deg": np.full(n, 2.0)})
    refused(still, r"the input angle input_deg does not change over the first 200 rows: the rig is not turning")
    t = np.arange(n) / 50.0  # 50 Hz at 1600 r/min: 192 deg per sample
    coarse = write(tmp_path / "co.csv", {"time_s": t, "input_deg": np.mod(9600.0 * t, 360.0), "output_deg": np.mod(1600.0 * t, 360.0)})
    refused(coarse, r"input_deg advances about 168 deg per sample; at most 90 deg can be unwrapped")


def test_missing_file_and_directory_are_refused(tmp_path):
    with pytest.raises(DataError, match=r"nothere.csv: no such file"):
        open_recording(tmp_path / "nothere.csv")
    with pytest.raises(DataError, match=r"not a regular file"):
        open_recording(tmp_path)
