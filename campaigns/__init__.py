"""The built-in campaigns, shipped inside the package as ``pathbench.campaign_data`` (with
their claims/ and fragments/ files): ``pathbench run NAME`` runs one when no file NAME exists,
``pathbench list campaigns`` names them."""
