"""Train PPO or RecurrentPPO on a drop environment: ``python train.py --help``.

The training script itself, one readable file, is agents/training/train.py (also
``python -m agents.training.train``); this file only runs it.
"""
import sys

from agents.training.train import main

if __name__ == "__main__":
    sys.exit(main())
