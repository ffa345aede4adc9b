"""The application layer, over the engine: the use cases both front ends call, each a
function of a :class:`~camplan.core.plan.Plan` (:mod:`.usecases`), the failure and
placement studies (:mod:`.failures`), and how a running job and its result are said
(:mod:`.narration`). Nothing is imported here: the command line's start-up loads only
what a command needs."""
