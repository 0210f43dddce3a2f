"""`mbot-lab report`: the BotLab report's tables and figures, measured with one registry's
components (`measure`), written as Markdown (`tables`, `document`) and matplotlib figures
(`figures`, the optional extra ``mbot-lab[report]``)."""
