"""``table_devices`` beside the committed MetaDrive bench runs: one row per device, the paper's keyboard row beside."""

from paper_figures import bench_runs
from paper_figures.table_devices import BENCH_DEVICES, bench_rows


def test_the_metadrive_bench_rows_count_their_runs_and_carry_the_papers_keyboard_numbers():
    bench = bench_runs.bench_metadrive_rows()
    rows, notes = bench_rows()
    by_device = {r["device"]: r for r in rows}
    for device, teacher in BENCH_DEVICES.items():
        n = int((bench.teacher == teacher).sum())
        if n:
            assert by_device[device]["seeds"] == str(n) and by_device[device]["total data"] == "40000"
    assert by_device["keyboard"]["paper: success"] == "0.857"  # MetaDrive-Keyboard, the paper's PVP row
    assert all("no ordering" in n for n in notes)  # no HACO at 40K: the table claims nothing it cannot
