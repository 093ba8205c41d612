"""The compiled 1 kHz substep loop of ExoArm-v0 and ExoArmResidual-v0 (issue 8): MuJoCo's C API from numba
(``mujoco_capi``), the person's wrench (``human_wrench``), the whole env step (``substep_loop``), the env glue
(``fast_path``) and the check at first use (``self_test``). The Python path of ``ExoArmEnv`` stays the
reference; ``tests/test_compiled_loop.py`` holds both equal."""
