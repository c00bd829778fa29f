"""sitl --state-rate-hz: the virtual PX4 of a firmware built with ``rate_limit`` on its state topics.

Stock PX4 forwards an /fmu/out topic at most every 10 ms (100 Hz); a lab that flies a 150 Hz
companion loop builds its firmware with ``rate_limit: 150.`` on vehicle_attitude,
vehicle_angular_velocity and vehicle_odometry (docs/px4-dds.md). The option sets that rate for those
topics only.
"""
import pytest

from tiltmrac.runtime.cli import main
from tiltmrac.runtime.core.exit_codes import ExitCode
from tiltmrac.runtime.link.px4_msgs import VERSIONS
from tiltmrac.runtime.sitl.px4_dds import STATE_TOPICS, check_options, publish_interval_s


@pytest.mark.parametrize("version", VERSIONS)
def test_the_state_rate_sets_the_state_topics_only(version):
    for topic in STATE_TOPICS:
        assert publish_interval_s(topic, version) == pytest.approx(0.010)         # PX4's default cap
        assert publish_interval_s(topic, version, 150.0) == pytest.approx(1 / 150)
    for topic in ("vehicle_status", "timesync_status", "vehicle_command_ack"):
        assert publish_interval_s(topic, version, 150.0) == publish_interval_s(topic, version)


@pytest.mark.parametrize("rate", [0.0, -5.0, float("nan"), 151.0])
def test_a_state_rate_the_sitl_cannot_publish_is_refused(rate):
    with pytest.raises(ValueError, match="--state-rate-hz"):
        check_options(state_rate_hz=rate)


@pytest.mark.parametrize("args, says", [
    (["--autopilot", "px4-dds", "--state-rate-hz", "200"], "--state-rate-hz 200.0"),
    (["--state-rate-hz", "150"], "--state-rate-hz: only with --autopilot px4-dds"),
])
def test_bad_state_rates_are_one_line_and_bad_input(args, says, capsys, tmp_path):
    code = main(["sitl", "scenarios/paper_cart.toml", "--servo-link", str(tmp_path / "s"), *args])
    err = capsys.readouterr().err
    assert code == ExitCode.BAD_INPUT and says in err and err.count("\n") == 1, err
    assert not (tmp_path / "s").exists()
