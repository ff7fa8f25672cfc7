"""Train an agent: ``python train.py task=walker_walk agent=drqv2 [obs=state] [seed=3] [save_video=true]``.

Every option is in cfgs/; see the README for the common ones. A run that stops
for a reason it can explain (bad configuration, busy or unusable run directory,
NaN, unwritable log or snapshot, preemption) prints the reason without a
traceback and exits with the code listed in the README and pixel_b2pd/errors.py.
"""

import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from pixel_b2pd.config import check_run_dir_writable, install, with_resumed_options
from pixel_b2pd.errors import ConfigError, RunError

install()
started = False   # whether Hydra accepted the command line and called main()


@hydra.main(config_path="cfgs", config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> None:
    from pixel_b2pd.trainer import run

    global started
    started = True
    hydra_cfg = HydraConfig.get()
    code = run(cfg, Path(hydra_cfg.runtime.output_dir), list(hydra_cfg.overrides.task))
    if code:   # a finished run returns: a sweep's launcher (submitit's) collects the job's result
        sys.exit(code)


if __name__ == "__main__":
    try:
        sys.argv[1:] = with_resumed_options(sys.argv[1:])
        check_run_dir_writable(sys.argv[1:])
    except RunError as error:
        print(error, file=sys.stderr)
        sys.exit(error.exit_code)
    try:
        main()
    except SystemExit as stop:
        if stop.code != 1 or started or "-m" in sys.argv or "--multirun" in sys.argv:
            raise   # a sweep's launcher exits 1 when a job failed: that job's log says why
        # Hydra refused the command line (an unknown task, agent or key, a malformed override, a value of the
        # wrong type) after its own message, which names neither the key meant nor the option's range.
        from pixel_b2pd.validation import override_message

        problem = override_message([arg for arg in sys.argv[1:] if "=" in arg and not arg.startswith("-")])
        if problem:
            print(problem, file=sys.stderr)
        sys.exit(ConfigError.exit_code)
