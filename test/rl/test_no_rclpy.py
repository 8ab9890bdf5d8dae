from __future__ import annotations

import subprocess
import sys

CODE = """
import sys
sys.modules['rclpy'] = None  # any import of rclpy now raises ImportError
import sas_ros.rl, sas_ros.rl.sac_discrete, sas_ros.rl.replay, sas_ros.rl.smdp, sas_ros.rl.skill_env
import sas_ros.rl.trainer, sas_ros.rl.baselines, sas_ros.tools.train
"""


def test_rl_modules_import_without_rclpy() -> None:
    result = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True, timeout=120, check=False)  # noqa: S603
    assert result.returncode == 0, result.stderr
