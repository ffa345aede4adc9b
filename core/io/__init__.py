"""What a plan becomes outside the program: the layout file (:mod:`.layout`), the crew
sheet (:mod:`.crew`), pictures of distributions (:mod:`.pictures`) and their PNG encoder
(:mod:`.png`)."""
