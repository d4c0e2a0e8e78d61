"""The paper's own numbers, typed in from its tables, each keyed by the table's label.

Every value is the paper's (mean; the ± is kept where the paper gives one, as ``*_pm``); a dash in the
paper is None. These are data to print beside ours, never used to compute anything. Rows are keyed by
our ``--algo`` name where we offer the method (``expert`` is the paper's "Human Demo." row).
"""

from __future__ import annotations

from typing import Any

#: Table ``tab:comparing-hl-methods`` (MetaDrive-Keyboard). Human data in transitions (rate in
#: brackets in the paper), total data in transitions, total safety cost = crashes during training.
TABLE_METHODS_LABEL = "tab:comparing-hl-methods"
TABLE_METHODS: dict[str, dict[str, Any]] = {
    "sac": {"method": "SAC", "human_data": None, "rate": None, "total_data": 1_000_000, "safety_cost": 2760,
            "return": 386.77, "return_pm": 35.1, "cost": 0.73, "success": 0.82, "success_pm": 0.18},
    "ppo": {"method": "PPO", "human_data": None, "rate": None, "total_data": 1_000_000, "safety_cost": 24340,
            "return": 335.39, "return_pm": 12.41, "cost": 3.41, "success": 0.69, "success_pm": 0.08},
    "td3": {"method": "TD3", "human_data": None, "rate": None, "total_data": 1_000_000, "safety_cost": 1740,
            "return": 318.12, "return_pm": 21.9, "cost": 0.47, "success": 0.70, "success_pm": 0.09},
    "sac-lag": {"method": "SAC-Lag", "human_data": None, "rate": None, "total_data": 1_000_000, "safety_cost": 1840,
                "return": 351.96, "return_pm": 101.88, "cost": 0.72, "success": 0.73, "success_pm": 0.29},
    "ppo-lag": {"method": "PPO-Lag", "human_data": None, "rate": None, "total_data": 1_000_000,
                "safety_cost": 11640, "return": 299.99, "cost": 1.18, "success": 0.51},
    "cpo": {"method": "CPO", "human_data": None, "rate": None, "total_data": 1_000_000, "safety_cost": 4360,
            "return": 194.06, "cost": 1.71, "success": 0.21},
    "expert": {"method": "Human Demo.", "human_data": 30_000, "rate": None, "total_data": None, "safety_cost": 39,
               "return": 347.523, "cost": 0.39, "success": 0.97},
    "bc": {"method": "BC", "human_data": 30_000, "rate": 1.0, "total_data": None, "safety_cost": None,
           "return": 113.32, "cost": 2.171, "success": 0.073},
    "gail": {"method": "GAIL", "human_data": 30_000, "rate": 0.015, "total_data": 2_000_000, "safety_cost": 25900,
             "return": 81.51, "cost": 1.308, "success": 0.0},
    "hg-dagger": {"method": "HG-DAgger", "human_data": 39_000, "rate": 0.76, "total_data": 51_000, "safety_cost": 56,
                  "return": 116.393, "cost": 1.979, "success": 0.045},
    "iwr": {"method": "IWR", "human_data": 35_800, "rate": 0.79, "total_data": 45_000, "safety_cost": 52,
            "return": 226.221, "cost": 1.457, "success": 0.465},
    "haco": {"method": "HACO", "human_data": 19_200, "rate": 0.48, "total_data": 40_000, "safety_cost": 130,
             "return": 143.287, "cost": 1.645, "success": 0.139},
    "pvp-no-td": {"method": "PVP w/o TD", "human_data": 13_500, "rate": 0.34, "total_data": 40_500, "safety_cost": 70,
                  "return": 252.447, "cost": 1.277, "success": 0.220},
    "pvp-reward": {"method": "PVP w/ Reward", "human_data": 12_800, "rate": 0.32, "total_data": 40_000,
                   "safety_cost": 30, "return": 319.383, "cost": 0.767, "success": 0.755},
    "pvp": {"method": "PVP (Ours)", "human_data": 14_600, "rate": 0.37, "total_data": 40_000, "safety_cost": 76.8,
            "safety_cost_pm": 9.3, "return": 353.636, "return_pm": 23.7, "cost": 0.898, "cost_pm": 0.15,
            "success": 0.857, "success_pm": 0.04},
}

#: Table ``tab:carla-exp-ablation`` (CARLA, wheel): human data, test route completion, test success.
TABLE_ABLATIONS_LABEL = "tab:carla-exp-ablation"
TABLE_ABLATIONS: dict[str, dict[str, Any]] = {
    "haco": {"method": "HACO", "human_data": 4_800, "route_completion": 0.52, "success": 0.40},
    "haco-no-sp": {"method": "HACO w/o SP", "human_data": 5_100, "route_completion": 0.49, "success": 0.20},
    "pvp-no-bb": {"method": "PVP w/o BB", "human_data": 2_800, "route_completion": 0.62, "success": 0.33},
    "pvp-no-nb": {"method": "PVP w/o NB", "human_data": 4_200, "route_completion": 0.708, "success": 0.33},
    "pvp-reward": {"method": "PVP w/ Rew.", "human_data": 4_400, "route_completion": 0.793, "success": 0.467},
    "pvp-sp": {"method": "PVP w/ SP", "human_data": 12_300, "route_completion": 0.40, "success": 0.20},
    "pvp-cql": {"method": "PVP w/ CQL", "human_data": 8_000, "route_completion": 0.622, "success": 0.266},
    "pvp": {"method": "PVP (Ours)", "human_data": 6_600, "route_completion": 0.92, "route_completion_pm": 0.05,
            "success": 0.73, "success_pm": 0.08},
}
#: "PVP w/o TD" is not in the CARLA table; its paper row is the MetaDrive one of Table 1.
ABLATION_FALLBACK = {"pvp-no-td": TABLE_METHODS_LABEL}

#: Table ``table:input-devices`` (MetaDrive): per device, HACO and PVP.
TABLE_DEVICES_LABEL = "table:input-devices"
TABLE_DEVICES: dict[tuple[str, str], dict[str, Any]] = {
    ("wheel", "haco"): {"human_data": 21_200, "rate": 0.53, "total_data": 40_000, "safety_cost": 42,
                        "return": 250.039, "cost": 1.453, "success": 0.355},
    ("wheel", "pvp"): {"human_data": 10_300, "rate": 0.26, "total_data": 40_000, "safety_cost": 12,
                       "return": 336.657, "cost": 1.543, "success": 0.808},
    ("gamepad", "haco"): {"human_data": 28_400, "rate": 0.71, "total_data": 40_000, "safety_cost": 55,
                          "return": 71.37, "cost": 1.97, "success": 0.0},
    ("gamepad", "pvp"): {"human_data": 7_400, "rate": 0.19, "total_data": 40_000, "safety_cost": 21,
                         "return": 356.99, "cost": 1.31, "success": 0.920},
    ("keyboard", "haco"): {"human_data": 19_200, "rate": 0.48, "total_data": 40_000, "safety_cost": 130,
                           "return": 143.28, "cost": 1.645, "success": 0.139},
    ("keyboard", "pvp"): {"human_data": 14_600, "rate": 0.37, "total_data": 40_000, "safety_cost": 76,
                          "return": 353.636, "cost": 0.898, "success": 0.857},
}

#: Claims of ``figure:main-result`` and ``fig:minigrid-extra`` (curves only; the text's numbers).
MAIN_RESULT_LABEL = "figure:main-result"
MAIN_RESULT_CLAIMS = {
    "metadrive": "PVP reaches ~350 return in 37K steps; TD3 does not match it after 300K steps",
    "minigrid": "PVP solves MiniGrid two-room (and the appendix's empty/four-room) while vanilla DQN fails",
}
