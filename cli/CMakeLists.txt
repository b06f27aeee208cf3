# The digihyd program (placeholder).
