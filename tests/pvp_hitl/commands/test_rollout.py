"""``pvp-hitl rollout``: a fixed novice with a simulated human, its flags (each with its default) and its errors."""

from pvp_hitl import cli
from pvp_hitl.commands import rollout as rollout_cmd
from pvp_hitl.commands.human_flags import human_from_flags


def test_rollout_takes_release_after_and_profile_and_hands_them_to_the_human(capsys):
    args = rollout_cmd.parser().parse_args(["--release-after", "3", "--profile", "keyboard", "--delay", "1"])
    assert human_from_flags(args) == {"release_after": 3, "profile": "keyboard", "delay": 1}
    assert cli.main(["rollout", "--task", "minigrid-empty", "--steps", "50", "--release-after", "3"]) == 0
    assert '"steps": 50' in capsys.readouterr().out
    assert cli.main(["rollout", "--task", "minigrid-empty", "--steps", "50", "--profile", "keyboard"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("pvp-hitl rollout: error: profile: profile 'keyboard' applies to "
                                                   "continuous actions; task 'minigrid-empty' is discrete")


def test_rollout_help_documents_every_flag_with_its_default(capsys):
    try:
        assert cli.main(["rollout", "--help"]) == 0
    except SystemExit as done:  # argparse's own exit, where the command does not catch it
        assert done.code == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    for flag in ("--task", "--novice", "--steps", "--seed"):
        i = next(i for i, ln in enumerate(lines) if ln.strip().startswith(flag))
        assert "(default " in " ".join(lines[i:i + 3]), flag
