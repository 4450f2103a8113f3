"""Hydra entry point: python -m parl.main action=apf seed=0,1,2 -m"""
from __future__ import annotations

import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

CONF_DIR = str(Path(__file__).resolve().parents[1] / "conf")


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="config")
def main(cfg: DictConfig) -> float:
    from parl.config import ConfigError, validate
    if cfg.resume is not None:
        # Continue with the run's own config: `resume=<dir>` alone is enough.
        run_dir = Path(cfg.resume)
        if not (run_dir / "checkpoint.pt").is_file() or not (run_dir / "config.yaml").is_file():
            print(f"parl: invalid config: resume={cfg.resume!r}: not a run directory with a checkpoint.pt "
                  "and config.yaml", file=sys.stderr)
            sys.exit(2)
        cfg = OmegaConf.load(run_dir / "config.yaml")
        cfg.resume = str(run_dir)
    else:
        run_dir = Path(HydraConfig.get().runtime.output_dir)
    try:
        validate(cfg)
    except ConfigError as e:
        print(f"parl: invalid config: {e}", file=sys.stderr)
        sys.exit(2)
    from parl.training.loop import train
    (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
    summary = train(cfg, run_dir)
    if summary["interrupted"]:
        print(f"parl: interrupted; checkpoint saved. Resume with: python -m parl.main resume={run_dir}",
              file=sys.stderr)
    else:
        print(f"parl: done: {summary['physics_steps']} physics steps, {summary['episodes']} episodes, "
              f"{summary['wall_time_s']} s; last eval success {summary['last_eval_success']}; outputs in {run_dir}")
    return float(summary["last_eval_success"] or 0.0)


if __name__ == "__main__":
    main()
