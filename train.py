"""Train an agent: ``python train.py task=walker_walk agent=drqv2 [obs=state] [seed=3] [save_video=true]``.

Every option is in cfgs/; see the README for the common ones. A run that stops
for a reason it can explain (bad configuration, unusable snapshot, NaN,
unwritable log, preemption) prints the reason without a traceback and exits
with the code listed in pixel_b2pd/errors.py.
"""

import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from pixel_b2pd.config import check_run_dir_writable, install, with_resumed_options
from pixel_b2pd.errors import INTERRUPTED_EXIT_CODE, RunError

install()


@hydra.main(config_path="cfgs", config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> None:
    from pixel_b2pd.trainer import Workspace

    hydra_cfg = HydraConfig.get()
    try:
        workspace = Workspace(cfg, Path(hydra_cfg.runtime.output_dir), overrides=list(hydra_cfg.overrides.task))
        workspace.train()
    except RunError as error:
        print(f"\n{error}", file=sys.stderr, flush=True)
        sys.exit(error.exit_code)
    except KeyboardInterrupt:   # Ctrl-C while the run is being built; once it trains, Ctrl-C is SIGTERM's stop
        print("\nInterrupted before training started; no snapshot was written and nothing to keep.",
              file=sys.stderr, flush=True)
        sys.exit(INTERRUPTED_EXIT_CODE)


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
        # Hydra exits 1 after its own message, which for an override of a missing key is only "not in
        # struct": compose again, after the failure only, to name the keys meant.
        from pixel_b2pd.errors import ConfigError
        from pixel_b2pd.validation import missing_key_message

        problem = stop.code == 1 and missing_key_message(
            [arg for arg in sys.argv[1:] if "=" in arg and not arg.startswith("-")])
        if problem:
            print(problem, file=sys.stderr)
            sys.exit(ConfigError.exit_code)
        raise
