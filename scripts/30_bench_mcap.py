"""Benchmark: one paper cycle recorded to MCAP at 100 Hz. Prints the write time [s] and file size [bytes]
(targets: < 1 s, < 1 MB), and for the README's choices the size with exact doubles instead of float32
precision and with the same messages JSON-encoded instead of protobuf.

    python scripts/30_bench_mcap.py [--solution models/solutions/paper-energy.json] [--rate 100]
"""

from __future__ import annotations

import argparse
import io
import json
import sys
import tempfile
import time
from pathlib import Path

from google.protobuf import json_format
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer
from mcap_protobuf.decoder import DecoderFactory

from gaik_sim import record as mcaplog
from gaik_sim.model.mjcf import ROBOT_XML_PATH, SCENE_XML_PATH
from gaik_sim.model.robot_file import load_robot
from gaik_sim.sim.cycle import simulate_cycle
from gaik_sim.solution import load_solution

ROOT = Path(__file__).resolve().parent.parent
PAPER_ENERGY = ROOT / "models" / "solutions" / "paper-energy.json"
TARGET_WRITE_S = 1.0
TARGET_SIZE_BYTES = 1_000_000


def json_encoded_size(path: Path) -> int:
    """Bytes of the same recording with every protobuf message re-encoded as Foxglove JSON
    (timestamps as {sec, nsec}, all fields written), same chunking and zstd."""
    buf = io.BytesIO()
    writer = Writer(buf, chunk_size=mcaplog.CHUNK_SIZE_BYTES, compression=CompressionType.ZSTD)
    writer.start(profile="", library="bench")
    channels = {}

    def stamp_fix(obj, t_ns):
        if isinstance(obj, dict):
            return {
                k: (
                    {"sec": t_ns // 1_000_000_000, "nsec": t_ns % 1_000_000_000}
                    if k == "timestamp"
                    else stamp_fix(v, t_ns)
                )
                for k, v in obj.items()
            }
        if isinstance(obj, list):
            return [stamp_fix(v, t_ns) for v in obj]
        return obj

    with path.open("rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for schema, channel, message in reader.iter_messages():
            if channel.topic not in channels:
                sid = writer.register_schema(schema.name, "jsonschema", b"{}")
                channels[channel.topic] = writer.register_channel(channel.topic, "json", sid)
            if channel.message_encoding == "json":
                data = message.data
            else:
                decoded = DecoderFactory().decoder_for(channel.message_encoding, schema)(
                    message.data
                )
                doc = json_format.MessageToDict(
                    decoded,
                    preserving_proto_field_name=True,
                    always_print_fields_with_no_presence=True,
                )
                data = json.dumps(stamp_fix(doc, message.log_time), separators=(",", ":")).encode()
            writer.add_message(
                channels[channel.topic], message.log_time, data, message.publish_time
            )
    writer.finish()
    return len(buf.getvalue())


def bench(solution_path: Path = PAPER_ENERGY, rate_hz: float = 100.0, repeats: int = 3) -> dict:
    """Simulate one cycle, then time `write_cycle_mcap` (best of `repeats`) and measure the file."""
    robot = load_robot()
    solution = load_solution(solution_path, robot)
    result = simulate_cycle(
        robot,
        solution.joints_clipped(robot),
        solution.points_m,
        timestep_s=0.001,
        sample_rate_hz=rate_hz,
        balancing=True,
    )
    mjcf_files = {
        "scene.xml": SCENE_XML_PATH.read_text(),
        "irb6400fhd.xml": ROBOT_XML_PATH.read_text(),
    }

    def write(path: Path, **kw) -> float:
        t0 = time.perf_counter()
        mcaplog.write_cycle_mcap(
            path,
            result.trace,
            robot=robot,
            solution=solution,
            mjcf_files=mjcf_files,
            settings=result.summary["settings"],
            summary=result.summary,
            **kw,
        )
        return time.perf_counter() - t0

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "cycle.mcap"
        times = [write(path) for _ in range(repeats)]
        size = path.stat().st_size
        write(Path(tmp) / "exact.mcap", mantissa_bits=52)
        exact_size = (Path(tmp) / "exact.mcap").stat().st_size
        json_size = json_encoded_size(path)
        t0 = time.perf_counter()
        mcaplog.read_cycle(path)
        read_s = time.perf_counter() - t0
    return {
        "solution": str(solution_path),
        "rate_hz": rate_hz,
        "samples": result.trace.n_samples,
        "cycle_s": float(result.trace.time_s[-1]),
        "write_s": min(times),
        "size_bytes": size,
        "exact_size_bytes": exact_size,
        "json_size_bytes": json_size,
        "read_s": read_s,
    }


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--solution", type=Path, default=PAPER_ENERGY)
    p.add_argument("--rate", type=float, default=100.0, help="recording sample rate [Hz]")
    args = p.parse_args(argv)
    r = bench(args.solution, args.rate)
    print(
        f"{Path(r['solution']).name}: {r['cycle_s']:.2f} s of cycle, {r['samples']} samples at {r['rate_hz']:g} Hz"
    )
    print(
        f"MCAP written in {r['write_s']:.3f} s (target < {TARGET_WRITE_S:g} s), "
        f"{r['size_bytes']:,} bytes (target < {TARGET_SIZE_BYTES:,}); read back in {r['read_s']:.3f} s"
    )
    print(
        f"with exact doubles (mantissa_bits=52): {r['exact_size_bytes']:,} bytes; "
        f"same messages JSON-encoded: {r['json_size_bytes']:,} bytes ({r['json_size_bytes'] / r['size_bytes']:.2f} x)"
    )
    ok = r["write_s"] < TARGET_WRITE_S and r["size_bytes"] < TARGET_SIZE_BYTES
    print("targets met" if ok else "TARGET MISSED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
