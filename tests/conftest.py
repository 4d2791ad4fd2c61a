"""Shared test set-up. Keep it small: fixtures that several test files need go here."""

import torch

# The tests use small batches; one thread is faster than two on the shared 2-core machine.
torch.set_num_threads(1)
