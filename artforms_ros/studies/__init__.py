"""The studies: in-process experiments, the seed reproduction, the IK comparator, the robustness suites, playback training, benchmarks and plots."""
