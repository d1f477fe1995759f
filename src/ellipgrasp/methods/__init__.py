"""Ways to judge a grasp; each module offers ``evaluate_<name>(grasp, **options) -> Evaluation``."""
