"""Robot, vision, teleoperation and audio: interfaces plus their simulated implementations.

Stages talk to these through :mod:`teachbot.hardware.interfaces`; nothing here imports
the knowledge base. Importing this package imports nothing else (``scene`` and
``kinematics`` stay free of PyBullet).

=====================  ==========================================================
``interfaces``         protocols and plain data crossing to the stages
``scene``              ``teachbot-scene/1`` files and the thesis' named setups
``kinematics``         A465 DH model, FK, closed-form IK (pure numpy)
``a465``               URDF: arm, gripper with foam pads, eye-in-hand cameras
``models``             object geometry (platform, utensils on foam blocks, …)
``workcell``           one PyBullet world per instance, simulated time
``safety``             the Robot Safety Unit (§4.2.1)
``arm``                the Robot Agent: motion control, gripper, control right, stop
``pour``               the pour skill (§5.2.2)
``teleoperation``      the Teleoperation Agent, hand-pose files, demonstration records
``sources``            keyboard jogging and UDP hand-pose sources
``trajectories``       scripted hand-pose streams and grasp poses
``features``           contour features and identification (§4.2.4.1)
``vision``             the Vision Agent: exploration, detection, pose estimation
``quiet``              keeps PyBullet's C-level prints off stdout
``audio/``             microphone, ASR and TTS
=====================  ==========================================================
"""
