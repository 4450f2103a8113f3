# Sweeps on a Slurm cluster through submitit (one Slurm array job per sweep, one task per run):
#   python -m parl.main -m hydra/launcher=slurm action=apf,tcp_vel,tcp_pose,vices seed=0,1,2 \
#       hydra.launcher.partition=cpu hydra.sweep.dir=/shared/parl/paper
# A run is one single-threaded process (torch_threads=1: collection and SAC updates alternate) on CPU.
# Every field below is a hydra-submitit-launcher (SlurmQueueConf) field; see docs/launchers.md.
defaults:
  - submitit_slurm

partition: null          # sbatch --partition; null: the cluster's default partition
timeout_min: 1440        # wall-clock limit per run, minutes (24 h: an upper bound; set measured run time + margin)
cpus_per_task: 1         # cores per run (raise together with torch_threads)
gpus_per_node: 0         # parl trains on CPU
mem_gb: 4                # per run: torch + MuJoCo + a replay buffer of <= 200k decisions (tens of MB)
array_parallelism: 32    # at most this many runs of the sweep at once (Slurm array throttle %N)
setup:                   # shell lines run in the sbatch script before srun, e.g. the environment
  - "export OMP_NUM_THREADS=1"
  # - "source /path/to/parl/.venv/bin/activate"
# Timed-out runs: max_num_timeout: N requeues a run up to N times with the same overrides into the
# same sweep subdir, where parl.main continues from checkpoint.pt (written on submitit's SIGUSR2
# before submitit requeues; docs/launchers.md); set hydra.sweep.dir to a fixed path (no ${now:...}).
max_num_timeout: 0
