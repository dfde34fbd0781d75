"""The simulated kitchen: PyBullet scenes, the person, the Panda arm and the cameras.

pybullet is imported here first, with the build-time banner its C library prints on stderr held
back: the env, every episode and every command import it through this folder, and an error or a
user's own script must not begin with that line.
"""

from hri_demo.vocab.quiet import quiet_stderr

with quiet_stderr():
    import pybullet  # noqa: F401
