"""The workspace stage (paper Section 3): the free-space decomposition, its region graph, topological
paths through it, disc paths for key points and the narrow passages they take."""
