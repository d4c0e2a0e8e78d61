"""``table_devices`` beside the committed MetaDrive bench runs: one row per device, the paper's keyboard row beside."""

import pandas as pd

from paper_figures import bench_runs, metadrive_runs
from paper_figures.table_devices import BENCH_DEVICES, bench_rows


def test_the_metadrive_bench_rows_count_their_runs_and_carry_the_papers_keyboard_numbers():
    bench = bench_runs.bench_metadrive_rows()
    rows, notes = bench_rows(pd.DataFrame())  # no study runs: the bench's rows on every device
    by_device = {r["device"]: r for r in rows}
    for device, teacher in BENCH_DEVICES.items():
        n = int((bench.teacher == teacher).sum())
        if n:
            assert by_device[device]["seeds"] == str(n) and by_device[device]["total data"] == "40000"
    assert by_device["keyboard"]["paper: success"] == "0.857"  # MetaDrive-Keyboard, the paper's PVP row
    assert all("no ordering" in n for n in notes)  # no HACO at 40K: the table claims nothing it cannot


def test_the_study_replaces_the_bench_row_without_a_profile_and_orders_pvp_against_haco(tmp_path, md_study):
    dirs = md_study(tmp_path, [("authors", "pvp", [(1.0, 1.0, 0.2), (1.0, 1.0, 0.22)]),
                               ("authors", "haco", [(0.1, 0.1, 0.5), (0.15, 0.15, 0.56)]),
                               ("idm-guard", "pvp", [(0.3, 0.3, 0.2)]), ("authors", "iwr", [(0.5, 0.5, 0.8)])])
    rows, notes = bench_rows(metadrive_runs.table1_rows(dirs))
    none = [r["method"] for r in rows if r["device"] == "none"]
    assert none == ["haco (metadrive study, authors human)", "pvp (metadrive study, authors human)",
                    "pvp (metadrive study, idm-guard human)"]  # no bench row without a profile, no IWR
    assert "metadrive study, authors human: none: PVP success 1.00 vs HACO 0.12 (better)" in notes[0]
    assert notes[0].endswith("-> reproduces")
    assert "PVP and HACO not both run, so no ordering" in notes[1]
    assert [r["method"] for r in rows if r["device"] == "keyboard"] == ["pvp (metadrive bench)"]  # the bench's
