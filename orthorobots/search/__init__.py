"""Design searches over many analyses: the best design of a type, the best design of a family under constraints,
the smallest design for a task, and real robots compared with the orthogonal types."""
