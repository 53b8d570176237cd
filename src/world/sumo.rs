pub struct SumoWorld;
