"""The built-in course files, shipped inside the package as ``pathbench.course_files``
(found after the user's own folders: ``$PATHBENCH_COURSES``, then ``./courses``)."""
