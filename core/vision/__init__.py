"""What the cameras see of a scenario: E''' and its gradient (:mod:`.risk`), and the
limited views, coverage, holes and pixels of real lenses (:mod:`.views`)."""
