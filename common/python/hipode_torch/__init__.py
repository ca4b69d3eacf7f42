"""PyTorch versions of hipode's learners, written as their reference implementations write them
(CORL's td3_bc.py / iql.py / cql.py, BCQ's VAE): learners.py. One copy, imported by the PyTorch
learner stage (consumers/python/td3bc_learner.py), the benchmark peer (tests/bench/
torch_td3bc_step.py) and the reference maker of the C++ learners' tests (tests/nn/
make_torch_reference.py). Needs only torch (Debian's python3-torch), not the bus library.
"""
