"""Drawing: pictures of walks (stick figures, footfalls, GIF/MP4) and state diagrams (Graphviz).
Optional heavy libraries are imported inside the functions that need them."""
