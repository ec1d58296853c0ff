"""A learning result adapted to object poses, for tests of the adaptation itself (§3.3.4)."""

from teachbot.learning.adaptation import adapt


def adapt_result(result, objects, robot_pose, scheme: str = "II"):
    """``adapt`` for a successful LearningResult: names and engagement samples come from it."""
    names = [o.name for o in result.demo.objects]
    samples = [g.index for g in result.engagements if g.object_index is not None]
    return adapt(result.generalization, objects, robot_pose, names=names, scheme=scheme, engagement_samples=samples)
